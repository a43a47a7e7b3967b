//! robot crate (under construction).
