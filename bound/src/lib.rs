//! Static worst-case cycle bounds (under construction).
