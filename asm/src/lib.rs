//! asm crate (under construction).
