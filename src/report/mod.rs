//! What bgl writes: equations as text or JSON, trajectories as CSV, plots as SVG.

mod causality;
mod csv;
mod envelope;
pub(crate) mod equations;
mod graph;
mod graph_svg;
mod layout;
mod linear;
mod monte_carlo;
mod plot;
mod run;
mod select;
mod sensitivity;
mod summary;
mod text_plot;

pub use causality::{causality_json, causality_text};
pub use csv::{format_value, trajectory_csv, CsvWriter};
pub use envelope::envelope_svg;
pub use equations::{equations_json, equations_text};
pub use graph::graph_dot;
pub use graph_svg::graph_svg;
pub use linear::{
    bode_csv, linear_json, linear_matlab, linear_text, modes_text, transfer_json, transfer_text,
};
pub use monte_carlo::{histograms_svg, monte_carlo_text};
pub use plot::{bode_svg, column_units, trajectory_svg};
pub use run::{model_summary, run_report, step_csv};
pub use select::{select_columns, select_panels};
pub use sensitivity::{sensitivity_json, sensitivity_text, SummarySensitivity};
pub use summary::{
    json_number, limits_json, limits_text, summarise, summary_json, summary_text, ColumnSummary,
    Summary,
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

/// A temporary file and the target it becomes.
type Rename = Option<(PathBuf, PathBuf)>;

/// Where a streamed output goes: standard output without a path, else a temporary file
/// beside the target (written to directly where the target is no regular file).
fn open_target(path: Option<&Path>) -> io::Result<(Box<dyn io::Write + Send>, Rename)> {
    Ok(match path {
        None => (Box::new(io::stdout()), None),
        Some(p) => match temporary(p)? {
            Some(tmp) => {
                let file = std::fs::File::create(&tmp).inspect_err(|_| settled(&tmp))?;
                (Box::new(file), Some((tmp, p.to_path_buf())))
            }
            None => (
                Box::new(std::fs::OpenOptions::new().write(true).open(p)?),
                None,
            ),
        },
    })
}

/// The temporary file becomes its target (`keep`) or goes.
fn settle(rename: Rename, keep: bool) -> io::Result<()> {
    let Some((tmp, target)) = rename else {
        return Ok(());
    };
    let renamed = if keep {
        std::fs::rename(&tmp, &target)
    } else {
        Ok(())
    };
    if !keep || renamed.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    settled(&tmp);
    renamed
}

/// An output written as it comes, whole or not at all: [`StreamedFile::commit`] gives
/// the file its name; dropped before that, it is removed.
pub struct StreamedFile {
    out: io::BufWriter<Box<dyn io::Write + Send>>,
    rename: Rename,
}

impl StreamedFile {
    /// To `path`, or standard output.
    pub fn create(path: Option<&Path>) -> io::Result<StreamedFile> {
        let (file, rename) = open_target(path)?;
        Ok(StreamedFile {
            out: io::BufWriter::with_capacity(1 << 16, file),
            rename,
        })
    }

    pub fn write(&mut self, text: &str) -> io::Result<()> {
        io::Write::write_all(&mut self.out, text.as_bytes())
    }

    pub fn commit(mut self) -> io::Result<()> {
        io::Write::flush(&mut self.out)?;
        settle(self.rename.take(), true)
    }
}

impl Drop for StreamedFile {
    fn drop(&mut self) {
        let _ = settle(self.rename.take(), false);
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
