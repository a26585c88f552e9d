//! Python bindings (stub)
