//! bgl's integration tests, in one binary (linking SUNDIALS once): each file is a module.

mod analytic;
mod cli;
mod common;
mod components;
mod diagnostics;
mod energy;
mod exports;
mod first_models;
mod landing_gear;
mod linear;
mod loops;
mod lsp;
mod multibody;
mod nonlinear;
mod parser;
mod properties;
mod repl;
mod robustness;
mod sensitivity;
mod studies;
mod transcripts;
mod units;
