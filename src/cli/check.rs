//! `bgl check`: analyse a model and summarise it in one line.

use super::output::{fail, write_output};
use super::{Format, Outcome};
use crate::diagnostics;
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
    let result = session.load_file(&args.file).map(|a| {
        let g = &a.model.graph;
        (
            report::model_summary(a),
            serde_json::json!({
                "ok": true, "model": a.model.name, "elements": g.element_count(),
                "junctions": g.graph.node_count() - g.element_count(), "bonds": g.bond_count(),
                "states": a.equations.states.len(), "diagnostics": [],
            }),
        )
    });
    match (args.format, result) {
        (Format::Text, Ok((line, _))) => {
            if let Ok(a) = session.analysis() {
                super::output::print_diagnostics(&a.warnings, session.sources());
            }
            write_output(None, &format!("{line}\n"))
        }
        (Format::Json, Ok((_, json))) => write_output(None, &format!("{json}\n")),
        (Format::Text, Err(diags)) => fail(&diags, session.sources()),
        (Format::Json, Err(diags)) => {
            let v = serde_json::json!({"ok": false, "diagnostics": diagnostics::to_json(&diags, session.sources())});
            match write_output(None, &format!("{v}\n")) {
                Outcome::Ok => super::output::outcome_of(&diags),
                failed => failed,
            }
        }
    }
}
