//! synthesis (under construction).
