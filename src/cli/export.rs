//! `bgl export`: the model written for another tool (see [`crate::export`]).

use super::output::{distinct_outputs, fail, usage};
use super::{apply_set, load, Outcome, StyleArg};
use crate::diagnostics::{code, Diagnostic};
use crate::export::{fmu::Kind, Target, Tools};
use crate::pipeline::SimulationOptions;
use crate::report;
use crate::Session;
use std::path::{Path, PathBuf};

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum To {
    /// A C file with the right-hand side, Jacobian and outputs, and a driver (-o DIR)
    C,
    /// An FMI 2.0 FMU for Model Exchange and Co-Simulation (-o MODEL.fmu; compiled with cc)
    Fmu,
    /// MATLAB/Octave functions and an ode15s driver script (-o DIR)
    Matlab,
    /// A flat Modelica model (-o MODEL.mo)
    Modelica,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum KindArg {
    Me,
    Cs,
    Both,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// What to write for
    #[arg(long, value_enum)]
    to: To,
    /// Where: a folder for C and MATLAB, a file for an FMU or Modelica
    #[arg(short, long = "output", value_name = "OUT")]
    output: PathBuf,
    /// Set a parameter's default in the export (repeatable): a bound one keeps the value
    /// given; an instance's argument (`tyre.k`) becomes a parameter of the export
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// The FMU's interfaces: Model Exchange, Co-Simulation (CVODE inside), or both
    #[arg(long, value_enum, default_value_t = KindArg::Both)]
    kind: KindArg,
    /// MATLAB's names: the model's, or CAMP-G's (states P5, Q2; moduli I5, C2)
    #[arg(long, value_enum, default_value_t = StyleArg::Element)]
    style: StyleArg,
    /// The export's stop time [default: the model's experiment]
    #[arg(long, allow_hyphen_values = true)]
    stop: Option<f64>,
}

/// Whether the target writes a folder of files rather than one file.
fn writes_folder(to: To) -> bool {
    matches!(to, To::C | To::Matlab)
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    if !writes_folder(args.to) {
        if let Err(o) = distinct_outputs(&args.file, &[Some(&args.output)]) {
            return o;
        }
    }
    if let Err(o) = load(session, &args.file) {
        return o;
    }
    if let Err(o) = apply_set(session, &args.set) {
        return o;
    }
    let options = SimulationOptions {
        stop: args.stop,
        ..SimulationOptions::default()
    };
    let target = match args.to {
        To::C => Target::C,
        To::Fmu => Target::Fmu(match args.kind {
            KindArg::Me => Kind::ModelExchange,
            KindArg::Cs => Kind::CoSimulation,
            KindArg::Both => Kind::Both,
        }),
        To::Matlab => Target::Matlab(args.style.into()),
        To::Modelica => Target::Modelica,
    };
    // The C compiler of an FMU: `CC`, as make and cargo take it, else `cc`.
    let tools = Tools {
        cc: std::env::var_os("CC").unwrap_or_else(|| "cc".into()),
    };
    let files = match session.export(target, &options, &tools) {
        Ok(f) => f,
        Err(d) => return fail(&d, session.sources()),
    };
    let paths: Vec<PathBuf> = if writes_folder(args.to) {
        files
            .iter()
            .map(|(name, _)| args.output.join(name))
            .collect()
    } else {
        vec![args.output.clone()]
    };
    let outputs: Vec<Option<&Path>> = paths.iter().map(|p| Some(p.as_path())).collect();
    if let Err(o) = distinct_outputs(&args.file, &outputs) {
        return o;
    }
    if writes_folder(args.to) {
        if let Err(e) = std::fs::create_dir_all(&args.output) {
            return cannot_write(&args.output, &e);
        }
    }
    // Every file is whole or absent: each is written beside its place and renamed.
    for (path, (_, contents)) in paths.iter().zip(&files) {
        if let Err(e) = report::write_atomic(path, contents) {
            return cannot_write(path, &e);
        }
    }
    Outcome::Ok
}

fn cannot_write(path: &Path, e: &std::io::Error) -> Outcome {
    usage(
        Diagnostic::error(code::IO, format!("cannot write `{}`: {e}", path.display()))
            .help("check that the folder can be made and written to"),
    )
}
