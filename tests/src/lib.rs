//! Cross-crate test helpers (see tests/*.rs).
