//! The taskc runtime: what a compiled task executes.
//!
//! This crate never sees a task file or its diagnostics: a Rust user can build the plans it
//! executes by hand. Its errors are typed values that say what to change.

pub mod atomic_write;
