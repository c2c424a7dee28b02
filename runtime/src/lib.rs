//! The taskc runtime: what a compiled task executes.
//!
//! This crate never sees a task file or its diagnostics: a Rust user can build the plans it
//! executes by hand. Its errors are typed values that say what to change. Equation numbers
//! in the documentation are those of Tanwani & Calinon, RA-L 2016.

pub mod data;
pub mod dense;
pub mod error;
pub mod frames;
pub mod gaussian;
pub mod gmm;
pub mod gmr;
pub mod hmm;
pub mod hsmm;
pub mod input;
pub mod kernels;
pub mod kmeans;
pub mod layout;
pub mod lqt;
pub mod metrics;
pub mod model_file;
pub mod observations;
pub mod output;
pub mod plan;
pub mod pog;
pub mod quat;
pub mod sim;
pub mod skill;
pub mod synthetic;
pub mod trajectory;
