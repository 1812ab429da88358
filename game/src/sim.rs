//! The player simulation (placeholder).
