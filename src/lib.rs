//! bgl: an acausal bond-graph modelling language.
//!
//! # A session
//!
//! Every front end (the command line and the REPL, and the language server, sweeps,
//! exports and Python module to come) goes through a [`Session`]: it holds the sources,
//! the component libraries (parsed once), the loaded model and the parameter values set on
//! it. Load a model, change it, and ask for its equations or a run:
//!
//! ```
//! use bgl::pipeline::SimulationOptions;
//! use bgl::Session;
//!
//! let mut session = Session::new();
//! session
//!     .load_text(
//!         "oscillator.bgl",
//!         "model Oscillator
//!            parameter Real k = 100;
//!            Se push(e = 1);  I mass(I = 1);  C spring(C = 1/k);  1 v;
//!            bond push -> v;  bond v -> mass;  bond v -> spring;
//!            experiment(stop = 1, interval = 0.01);
//!          end Oscillator;",
//!     )
//!     .expect("the model is right");
//! let equations = session
//!     .equations_text(bgl::equations::Style::Element)
//!     .expect("equations");
//! assert!(equations.contains("der(spring.q) = mass.p"));
//!
//! // The spring stretches to F/k = 0.01 and back: twice that at most.
//! let run = session.simulate(&SimulationOptions::default()).expect("a run");
//! let q = run.column("spring.q").expect("a state");
//! let peak = q.iter().cloned().fold(0.0, f64::max);
//! assert!((peak - 0.02).abs() < 1e-4);
//!
//! // A parameter changed: the same compiled program runs again, with k = 400.
//! session.set("k", 400.0).expect("k is a parameter");
//! let stiffer = session.simulate(&SimulationOptions::default()).expect("a run");
//! let peak = stiffer.column("spring.q").expect("a state").iter().cloned().fold(0.0, f64::max);
//! assert!((peak - 0.005).abs() < 1e-4);
//!
//! // Declarations added (and removed, by name): a damper in series, ζ = R/(2√(k·m)) =
//! // 0.25, overshoots the static 1/k by exp(−πζ/√(1−ζ²)) = 44 %.
//! session.add("R damper(R = 10);  bond v -> damper;").expect("a damper");
//! let damped = session.simulate(&SimulationOptions::default()).expect("a run");
//! let peak = damped.column("spring.q").expect("a state").iter().cloned().fold(0.0, f64::max);
//! assert!((peak - 0.0025 * 1.4443).abs() < 1e-4);
//! session.remove("damper").expect("the damper and its bond go");
//!
//! // Mistakes are diagnostics with a code, spans and a hint, never a panic.
//! let errors = session.load_text("bad.bgl", "model Bad I m(I = 1); bond m -> nowhere; end Bad;");
//! let errors = errors.err().expect("an unknown bond end");
//! assert_eq!(errors[0].code, "E0301");
//! print!("{}", bgl::diagnostics::render(&errors, session.sources(), false));
//! ```
//!
//! # The pipeline
//!
//! One module a stage: [`syntax`] (text → syntax tree), [`elaborate`] (→
//! [`model::Model`] with its [`graph::BondGraph`]), [`causality`] (SCAP), [`equations`]
//! (state equations), [`compile`] (numeric programs, parameters as inputs), [`solve`]
//! (CVODE and IDA), [`report`] (CSV, JSON, plots), [`analysis`] (linear analysis).
//! [`pipeline`] strings them together; [`session`] holds what they computed; [`repl`] is
//! the REPL's language, apart from any terminal.

pub mod analysis;
pub mod audit;
pub mod causality;
pub mod cli;
pub mod compile;
pub mod diagnostics;
pub mod elaborate;
pub mod equations;
pub mod export;
pub mod generate;
pub mod graph;
pub mod library;
pub mod lint;
pub mod lsp;
pub mod model;
pub mod pipeline;
pub mod repl;
pub mod report;
pub mod session;
pub mod solve;
pub mod source;
pub mod study;
pub use session::Session;
pub mod symbolic;
pub mod syntax;
pub mod units;

#[cfg(test)]
mod tests {
    /// One compilation serves runs on many threads.
    #[test]
    fn compiled_programs_are_send_and_sync() {
        fn shareable<T: Send + Sync>() {}
        shareable::<crate::compile::Program>();
        shareable::<crate::pipeline::Compiled>();
    }
}
