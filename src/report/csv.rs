use crate::pipeline::Trajectory;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A value with 12 significant digits, as `%.12g` would print it.
pub fn format_value(v: f64) -> String {
    let mut s = String::new();
    push_value(&mut s, v);
    s
}

/// The same, appended to `out` without allocating: one exact formatting in exponent
/// form, whose digits are then placed as `%g` places them.
pub fn push_value(out: &mut String, v: f64) {
    use std::fmt::Write;
    // Zero has no sign worth printing (`-0` from a product with a negative factor).
    if v == 0.0 {
        out.push('0');
        return;
    }
    if !v.is_finite() {
        let _ = write!(out, "{v}");
        return;
    }
    let mut buf = Digits::default();
    let _ = write!(buf, "{:.11e}", v.abs());
    let text = &buf.bytes[..buf.len];
    let e_at = text.iter().position(|&c| c == b'e').unwrap_or(text.len());
    let exponent: i32 = std::str::from_utf8(&text[e_at + 1..])
        .ok()
        .and_then(|e| e.parse().ok())
        .unwrap_or(0);
    // The twelve significant digits, without the point, and the last that is not 0.
    let digits: Vec<u8> = text[..e_at]
        .iter()
        .copied()
        .filter(|c| *c != b'.')
        .collect();
    let last = digits.iter().rposition(|&c| c != b'0').unwrap_or(0);
    let push = |out: &mut String, d: &[u8]| d.iter().for_each(|&c| out.push(c as char));
    if v < 0.0 {
        out.push('-');
    }
    // Fixed from 1e-4 up to 12 digits before the point, as C's `%g` chooses.
    if (-4..12).contains(&exponent) {
        if exponent >= 0 {
            let point = exponent as usize + 1;
            push(out, &digits[..point]);
            if last >= point {
                out.push('.');
                push(out, &digits[point..=last]);
            }
        } else {
            out.push_str("0.");
            (1..-exponent).for_each(|_| out.push('0'));
            push(out, &digits[..=last]);
        }
    } else {
        push(out, &digits[..1]);
        if last >= 1 {
            out.push('.');
            push(out, &digits[1..=last]);
        }
        let _ = write!(out, "e{exponent}");
    }
}

/// A formatted number on the stack: `{:.11e}` of a double is at most 19 bytes.
#[derive(Default)]
struct Digits {
    bytes: [u8; 32],
    len: usize,
}

impl std::fmt::Write for Digits {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        if end > self.bytes.len() {
            return Err(std::fmt::Error);
        }
        self.bytes[self.len..end].copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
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
        push_value(&mut self.line, time);
        for v in values {
            self.line.push(',');
            push_value(&mut self.line, *v);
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
        push_value(&mut out, *time);
        for v in row {
            out.push(',');
            push_value(&mut out, *v);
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
        // Rounding that carries into the next power of ten changes the form, as in C.
        assert_eq!(format_value(999_999_999_999.9), "1e12");
        assert_eq!(format_value(0.000099999999999999), "0.0001");
        assert_eq!(format_value(-123456.0), "-123456");
        assert_eq!(format_value(f64::MAX), "1.79769313486e308");
        assert_eq!(format_value(-5e-324), "-4.94065645841e-324");
    }
}
