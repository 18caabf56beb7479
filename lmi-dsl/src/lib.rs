//! lmi-dsl (under construction).
