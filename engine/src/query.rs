//! Collision queries (placeholder).
