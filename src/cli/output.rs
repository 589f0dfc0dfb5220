//! How the command line writes: diagnostics to standard error, results to standard output
//! or to files written whole, and how a command ends.

use super::Outcome;
use crate::diagnostics::{self, code, Category, Diagnostic};
use crate::report;
use crate::source::Sources;
use std::io::{IsTerminal, Write};
use std::path::Path;

fn color() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

/// Text for the user on standard error; a closed standard error is not worth a panic.
pub fn tell(text: &str) {
    let _ = std::io::stderr().write_all(text.as_bytes());
}

pub fn print_diagnostics(diags: &[Diagnostic], sources: &Sources) {
    // Nothing is left to report a failure to write to standard error with.
    let _ = std::io::stderr().write_all(diagnostics::render(diags, sources, color()).as_bytes());
}

/// Prints diagnostics and says how they end the command (by their codes' category).
pub fn fail(diags: &[Diagnostic], sources: &Sources) -> Outcome {
    print_diagnostics(diags, sources);
    outcome_of(diags)
}

pub fn outcome_of(diags: &[Diagnostic]) -> Outcome {
    match diagnostics::category(diags) {
        Some(Category::Usage) => Outcome::UsageError,
        Some(_) => Outcome::ModelError,
        None => Outcome::Ok,
    }
}

/// A usage error with nothing in a source to point at.
pub fn usage(diag: Diagnostic) -> Outcome {
    fail(&[diag], &Sources::new())
}

/// Whether two paths name the same file (or would, once written).
fn same_file(a: &Path, b: &Path) -> bool {
    let resolve = |p: &Path| {
        std::fs::canonicalize(p).ok().or_else(|| {
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
            let dir = std::fs::canonicalize(parent.unwrap_or(Path::new("."))).ok()?;
            Some(dir.join(p.file_name()?))
        })
    };
    match (resolve(a), resolve(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Refuses an output path that is the model itself or another output of the command.
pub fn distinct_outputs(input: &Path, outputs: &[Option<&Path>]) -> Result<(), Outcome> {
    let outputs: Vec<&Path> = outputs.iter().flatten().copied().collect();
    for (k, out) in outputs.iter().enumerate() {
        if same_file(out, input) {
            return Err(usage(
                Diagnostic::error(
                    code::USAGE,
                    format!(
                        "`{}` is the model file: it would be overwritten",
                        out.display()
                    ),
                )
                .help("write the results to another file"),
            ));
        }
        if outputs[..k].iter().any(|o| same_file(o, out)) {
            return Err(usage(
                Diagnostic::error(
                    code::USAGE,
                    format!("`{}` is given for two outputs", out.display()),
                )
                .help("give the CSV and the plot different files"),
            ));
        }
    }
    Ok(())
}

/// Writes to a file, whole or not at all, or to standard output; a closed pipe (`| head`)
/// ends quietly, any other failure is an error.
pub fn write_output(path: Option<&Path>, contents: &str) -> Outcome {
    match path {
        None => {
            let mut out = std::io::stdout().lock();
            match out.write_all(contents.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => Outcome::Ok,
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Outcome::Ok,
                Err(e) => usage(
                    Diagnostic::error(code::IO, format!("cannot write to standard output: {e}"))
                        .help("the output was not written: free space on the device, or write to a file with -o"),
                ),
            }
        }
        Some(p) => match report::write_atomic(p, contents.as_bytes()) {
            Ok(()) => Outcome::Ok,
            Err(e) => usage(
                Diagnostic::error(code::IO, format!("cannot write `{}`: {e}", p.display()))
                    .help("check that the folder exists and is writable"),
            ),
        },
    }
}

/// Writes JSON, pretty-printed, to standard output.
pub fn write_json(value: &serde_json::Value) -> Outcome {
    write_output(
        None,
        &format!(
            "{}\n",
            serde_json::to_string_pretty(value).unwrap_or_default()
        ),
    )
}

/// A failed write of a command's output: nothing of it was kept. Standard output closed
/// by its reader (`| head`), at whatever row, ends the command quietly.
pub fn cannot_write(output: Option<&Path>, e: &std::io::Error) -> Outcome {
    if output.is_none() && e.kind() == std::io::ErrorKind::BrokenPipe {
        return Outcome::Ok;
    }
    let what = output.map_or("standard output".to_string(), |p| {
        format!("`{}`", p.display())
    });
    usage(
        Diagnostic::error(code::IO, format!("cannot write {what}: {e}"))
            .help("nothing was kept: free space on the device, or write somewhere else with -o"),
    )
}

/// Draws `t`'s panels as SVG into `path` (whole or not at all).
pub fn write_plot(
    path: &Path,
    t: &crate::pipeline::Trajectory,
    title: &str,
    panels: &[Vec<usize>],
    units: &std::collections::HashMap<String, String>,
) -> Outcome {
    match report::trajectory_svg(t, title, panels, units) {
        Ok(svg) => write_output(Some(path), &svg),
        Err(e) => usage(
            Diagnostic::error(code::IO, format!("cannot draw the plot: {e}"))
                .help("report this as a bug"),
        ),
    }
}
