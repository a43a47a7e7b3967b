//! emu crate (under construction).
