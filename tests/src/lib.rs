//! Workspace-level tests live in tests/tests/; this library holds what they share with the
//! fuzzing campaign and the cargo-fuzz targets: the robustness harness.

pub mod fuzz;
