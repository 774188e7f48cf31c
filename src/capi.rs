//! placeholder (local only)
