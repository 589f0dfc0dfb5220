//! `bgl causality`: every bond's stroke, each storage element's causality, the loops.

use super::output::{write_json, write_output};
use super::{load, Format, Outcome};
use crate::report;
use crate::Session;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    let a = match load(session, &args.file) {
        Ok(a) => a,
        Err(o) => return o,
    };
    match args.format {
        Format::Text => write_output(None, &report::causality_text(a)),
        Format::Json => write_json(&report::causality_json(a)),
    }
}
