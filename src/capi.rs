//! C ABI over the agent (see issue: stable C ABI).
