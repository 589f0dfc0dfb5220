//! `bgl graph`: the bond graph with its causal strokes, as SVG (bgl's own drawing) or as
//! Graphviz's DOT.

use super::output::{distinct_outputs, usage, write_output};
use super::{load, Outcome};
use crate::diagnostics::{code, Diagnostic};
use crate::report;
use crate::Session;
use std::path::PathBuf;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Svg,
    Dot,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// Write the drawing here instead of standard output: `.svg` (bgl draws it) or `.dot`
    #[arg(short, long = "output-file", value_name = "OUT.svg|OUT.dot")]
    output: Option<PathBuf>,
    /// svg or dot [default: the output file's extension, else dot]
    #[arg(long)]
    format: Option<Format>,
    /// Draw the elements inside components rather than a box for each
    #[arg(long)]
    expand: bool,
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    let extension = args
        .output
        .as_ref()
        .and_then(|o| o.extension())
        .map(|e| e.to_string_lossy().to_lowercase());
    let format = match (args.format, extension.as_deref()) {
        (Some(f), _) => f,
        (None, Some("svg")) => Format::Svg,
        (None, Some("dot" | "gv") | None) => Format::Dot,
        (None, Some(other)) => {
            return usage(
                Diagnostic::error(
                    code::USAGE,
                    format!("`.{other}`: bgl draws the graph as SVG or DOT"),
                )
                .help("name the file .svg or .dot, or say which with --format svg|dot"),
            )
        }
    };
    if let Err(o) = distinct_outputs(&args.file, &[args.output.as_deref()]) {
        return o;
    }
    let a = match load(session, &args.file) {
        Ok(a) => a,
        Err(o) => return o,
    };
    let text = match format {
        Format::Svg => report::graph_svg(a, args.expand),
        Format::Dot => report::graph_dot(a),
    };
    write_output(args.output.as_deref(), &text)
}
