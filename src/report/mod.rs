//! What bgl writes: equations as text or JSON, trajectories as CSV, plots as SVG.

mod causality;
mod csv;
pub(crate) mod equations;
mod graph;
mod graph_svg;
mod layout;
mod linear;
mod plot;
mod run;
mod select;
mod summary;
mod text_plot;

pub use causality::{causality_json, causality_text};
pub use csv::{format_value, trajectory_csv, CsvWriter};
pub use equations::{equations_json, equations_text};
pub use graph::graph_dot;
pub use graph_svg::graph_svg;
pub use linear::{
    bode_csv, linear_json, linear_matlab, linear_text, modes_text, transfer_json, transfer_text,
};
pub use plot::{bode_svg, column_units, trajectory_svg};
pub use run::{model_summary, run_report, step_csv};
pub use select::{select_columns, select_panels};
pub use summary::{
    limits_json, limits_text, summarise, summary_json, summary_text, ColumnSummary, Summary,
};
pub use text_plot::text_plot;

use std::io;
use std::path::{Path, PathBuf};

/// Temporary files being written now, so that an interrupted run can remove them.
static PENDING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Removes the temporary files of writes still under way (on Ctrl-C or SIGTERM).
pub fn remove_pending() {
    if let Ok(pending) = PENDING.lock() {
        for p in pending.iter() {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Where a file is written before it takes its name: beside it, so that the rename does
/// not cross file systems. `None` for a target that is not a regular file (`/dev/null`, a
/// pipe), which is written to directly.
fn temporary(path: &Path) -> io::Result<Option<PathBuf>> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Ok(None);
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    if let Ok(mut pending) = PENDING.lock() {
        pending.push(tmp.clone());
    }
    Ok(Some(tmp))
}

/// The temporary file is gone: renamed, or removed.
fn settled(tmp: &Path) {
    if let Ok(mut pending) = PENDING.lock() {
        pending.retain(|p| p != tmp);
    }
}

/// Writes a file whole or not at all: a temporary file beside it, then a rename.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let Some(tmp) = temporary(path)? else {
        return std::fs::write(path, contents);
    };
    let result = std::fs::write(&tmp, contents).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    settled(&tmp);
    result
}
