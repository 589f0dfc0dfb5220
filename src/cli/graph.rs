//! `bgl graph`: the bond graph with its causal strokes, as Graphviz's DOT.

use super::output::{distinct_outputs, usage, write_output};
use super::{load, Outcome};
use crate::diagnostics::{code, Diagnostic};
use crate::report;
use crate::Session;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// Write the DOT here instead of standard output (`dot -Tsvg g.dot -o g.svg` draws it)
    #[arg(short, long = "output-file", value_name = "OUT.dot")]
    output: Option<PathBuf>,
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    if let Some(out) = &args.output {
        if out.extension().is_some_and(|e| e != "dot" && e != "gv") {
            return usage(
                Diagnostic::error(
                    code::USAGE,
                    format!("`{}`: bgl writes the graph as DOT", out.display()),
                )
                .help("name the file .dot, and draw it with Graphviz: `dot -Tsvg g.dot -o g.svg`"),
            );
        }
    }
    if let Err(o) = distinct_outputs(&args.file, &[args.output.as_deref()]) {
        return o;
    }
    let a = match load(session, &args.file) {
        Ok(a) => a,
        Err(o) => return o,
    };
    write_output(args.output.as_deref(), &report::graph_dot(a))
}
