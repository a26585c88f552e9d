//! Holder crate for the workspace-level validation tests (`tests/`) and benches (`benches/`).
