//! The procedural level generator (placeholder).
