//! Reading and writing SDPA sparse files (`.dat-s`). (Under construction.)
