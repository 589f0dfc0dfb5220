//! `bgl equations`: the state equations, in the model's names or CAMP-G's.

use super::output::{fail, write_json, write_output};
use super::{apply_set, load, Format, Outcome, StyleArg};
use crate::Session;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// `element`: der(I5.p) = … in the model's parameters; `campg`: dP5 = … in CAMP-G names
    #[arg(long, value_enum, default_value_t = StyleArg::Element)]
    style: StyleArg,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// Override a parameter, or an argument of an instance or element (`cart.m`): NAME=VALUE
    /// (repeatable)
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    if let Err(o) = load(session, &args.file).map(|_| ()) {
        return o;
    }
    if let Err(o) = apply_set(session, &args.set) {
        return o;
    }
    let style = args.style.into();
    match args.format {
        Format::Text => match session.equations_text(style) {
            Ok(text) => write_output(None, &text),
            Err(d) => fail(&d, session.sources()),
        },
        Format::Json => match session.equations_json(style) {
            Ok(v) => write_json(&v),
            Err(d) => fail(&d, session.sources()),
        },
    }
}
