//! bgl: an acausal bond-graph modelling language.
//!
//! The pipeline, one module a stage: [`syntax`] (text → syntax tree), [`elaborate`]
//! (→ [`model::Model`] with its [`graph::BondGraph`]), [`causality`] (SCAP),
//! [`equations`] (state equations), [`compile`] (numeric programs), [`solve`] (CVODE),
//! [`report`] (CSV, JSON, plots), [`analysis`] (linear analysis). [`pipeline`] strings
//! them together.

pub mod analysis;
pub mod causality;
pub mod cli;
pub mod compile;
pub mod diagnostics;
pub mod elaborate;
pub mod equations;
pub mod generate;
pub mod graph;
pub mod library;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod session;
pub mod solve;
pub mod source;
pub use session::Session;
pub mod symbolic;
pub mod syntax;
