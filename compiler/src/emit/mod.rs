//! `descent emit`: a mission turned into the code of a standalone solver crate.
//!
//! `expr.rs` writes IR expressions as straight-line Rust (the values an emitted crate computes
//! where the compiler evaluates the IR).

pub mod expr;
