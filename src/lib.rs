//! Placeholder library target of the workspace root package; the real code lives in `crates/`.
