use crate::pipeline::Trajectory;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A value with 12 significant digits, as `%.12g` would print it.
pub fn format_value(v: f64) -> String {
    // Zero has no sign worth printing (`-0` from a product with a negative factor).
    if v == 0.0 {
        return "0".to_string();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let exponent = v.abs().log10().floor() as i32;
    if (-5..12).contains(&exponent) {
        let decimals = (11 - exponent).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.')
        } else {
            &s
        };
        s.to_string()
    } else {
        let s = format!("{v:.11e}");
        match s.split_once('e') {
            Some((mantissa, exp)) => {
                let m = if mantissa.contains('.') {
                    mantissa.trim_end_matches('0').trim_end_matches('.')
                } else {
                    mantissa
                };
                format!("{m}e{exp}")
            }
            None => s,
        }
    }
}

/// A CSV written row by row as a run streams: to a temporary file beside the target,
/// renamed when [`CsvWriter::finish`] is called (a failed or stopped run leaves nothing
/// behind), or to standard output.
pub struct CsvWriter {
    out: BufWriter<Box<dyn Write>>,
    /// The temporary file and the target it becomes.
    rename: Option<(PathBuf, PathBuf)>,
    /// The first write that failed; the run stops there.
    pub error: Option<io::Error>,
    line: String,
}

impl CsvWriter {
    /// Starts the file (or standard output) with its header, `time,<names…>`.
    pub fn create(path: Option<&Path>, names: &[String]) -> io::Result<CsvWriter> {
        let (file, rename): (Box<dyn Write>, _) = match path {
            None => (Box::new(io::stdout()), None),
            Some(p) => match super::temporary(p)? {
                Some(tmp) => {
                    let file = std::fs::File::create(&tmp).inspect_err(|_| super::settled(&tmp))?;
                    (Box::new(file), Some((tmp, p.to_path_buf())))
                }
                None => (
                    Box::new(std::fs::OpenOptions::new().write(true).open(p)?),
                    None,
                ),
            },
        };
        let mut w = CsvWriter {
            out: BufWriter::with_capacity(1 << 16, file),
            rename,
            error: None,
            line: String::new(),
        };
        let header = format!("time,{}\n", names.join(","));
        if let Err(e) = w.out.write_all(header.as_bytes()) {
            w.error = Some(e);
        }
        Ok(w)
    }

    /// Writes one row; `false` once a write has failed.
    pub fn row(&mut self, time: f64, values: &[f64]) -> bool {
        if self.error.is_some() {
            return false;
        }
        self.line.clear();
        self.line.push_str(&format_value(time));
        for v in values {
            self.line.push(',');
            self.line.push_str(&format_value(*v));
        }
        self.line.push('\n');
        match self.out.write_all(self.line.as_bytes()) {
            Ok(()) => true,
            Err(e) => {
                self.error = Some(e);
                false
            }
        }
    }

    /// Flushes, and gives the file its name.
    pub fn finish(mut self) -> io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()?;
        if let Some((tmp, target)) = self.rename.take() {
            let renamed = std::fs::rename(&tmp, &target);
            if renamed.is_err() {
                let _ = std::fs::remove_file(&tmp);
            }
            super::settled(&tmp);
            renamed?;
        }
        Ok(())
    }
}

impl Drop for CsvWriter {
    /// Not finished: the temporary file goes.
    fn drop(&mut self) {
        if let Some((tmp, _)) = self.rename.take() {
            let _ = std::fs::remove_file(&tmp);
            super::settled(&tmp);
        }
    }
}

/// `time,<names…>` then one row per output time.
pub fn trajectory_csv(t: &Trajectory) -> String {
    let mut out = String::from("time");
    for n in &t.names {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    for (time, row) in t.times.iter().zip(&t.rows) {
        out.push_str(&format_value(*time));
        for v in row {
            out.push(',');
            out.push_str(&format_value(*v));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twelve_significant_digits() {
        assert_eq!(format_value(0.030000000000000002), "0.03");
        assert_eq!(format_value(-24.467_796_672_291_23), "-24.4677966723");
        assert_eq!(format_value(5.000065189250e-04), "0.000500006518925");
        assert_eq!(format_value(1.5e-9), "1.5e-9");
        assert_eq!(format_value(0.0), "0");
        assert_eq!(format_value(2.0e13), "2e13");
    }
}
