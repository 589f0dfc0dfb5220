use crate::pipeline::Trajectory;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// A value with 12 significant digits, as `%.12g` would print it.
pub fn format_value(v: f64) -> String {
    let mut s = String::new();
    push_value(&mut s, v);
    s
}

/// The same, appended to `out` without allocating. The shortest digits that read back as
/// `v` (zmij), rounded to twelve, are the twelve of the exact value (a normal double's
/// neighbours are too close for a 13-digit rounding boundary to lie between them) except
/// when the shortest end in a lone 5 at the thirteenth: then, and for subnormals, the
/// exact value is formatted.
pub fn push_value(out: &mut String, v: f64) {
    // Zero has no sign worth printing (`-0` from a product with a negative factor).
    if v == 0.0 {
        out.push('0');
        return;
    }
    if !v.is_finite() {
        use std::fmt::Write;
        let _ = write!(out, "{v}");
        return;
    }
    let (digits, exponent) = twelve_digits(v.abs());
    let last = digits.iter().rposition(|&c| c != b'0').unwrap_or(0);
    // ASCII digits only, so each byte is a char.
    let push = |out: &mut String, d: &[u8]| out.extend(d.iter().map(|&c| c as char));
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
        out.push('e');
        if exponent < 0 {
            out.push('-');
        }
        let mut e = itoa::Buffer::new();
        out.push_str(e.format(exponent.unsigned_abs()));
    }
}

/// The twelve significant digits of a positive finite `v`, correctly rounded, and the
/// decimal exponent of the first.
fn twelve_digits(v: f64) -> ([u8; 12], i32) {
    // A subnormal has fewer than 53 bits: its shortest digits can be fewer than twelve
    // correct ones (`5e-324` is 4.94065645841e-324).
    if v < f64::MIN_POSITIVE {
        return exact_twelve(v);
    }
    let (shortest, mut exponent) = digits_of(zmij::Buffer::new().format_finite(v));
    let mut digits = [b'0'; 12];
    let n = shortest.len();
    digits[..n.min(12)].copy_from_slice(&shortest.as_slice()[..n.min(12)]);
    if n <= 12 {
        return (digits, exponent);
    }
    if n == 13 && shortest.as_slice()[12] == b'5' {
        return exact_twelve(v);
    }
    if shortest.as_slice()[12] >= b'5' {
        // Round up, carrying; 999… becomes 100… one decade higher.
        match digits.iter().rposition(|&c| c != b'9') {
            Some(k) => {
                digits[k] += 1;
                digits[k + 1..].fill(b'0');
            }
            None => {
                digits = [b'0'; 12];
                digits[0] = b'1';
                exponent += 1;
            }
        }
    }
    (digits, exponent)
}

/// The significant digits of a formatted number (`123.45`, `1.5e-7`, `0.001`, `1e16`),
/// without leading or trailing zeros, and the decimal exponent of the first.
fn digits_of(text: &str) -> (Digits, i32) {
    let mut digits = Digits::default();
    // Digits seen before the point (leading zeros included), and zeros after the point
    // before the first significant digit.
    let (mut before_point, mut leading_zeros, mut point) = (0i32, 0i32, false);
    let mut bytes = text.bytes();
    let mut e = 0i32;
    while let Some(c) = bytes.next() {
        match c {
            b'.' => point = true,
            b'0'..=b'9' => {
                if !point {
                    before_point += 1;
                }
                if digits.len == 0 && c == b'0' {
                    leading_zeros += 1;
                } else {
                    digits.push(c);
                }
            }
            b'e' | b'E' => {
                let rest = text.get(text.len() - bytes.len()..).unwrap_or("0");
                e = rest.parse().unwrap_or(0);
                break;
            }
            _ => {}
        }
    }
    while digits.len > 1 && digits.bytes[digits.len - 1] == b'0' {
        digits.len -= 1;
    }
    (digits, before_point - 1 - leading_zeros + e)
}

/// Twelve digits by exact formatting (`{:.11e}`), for the ties shortest digits cannot tell.
fn exact_twelve(v: f64) -> ([u8; 12], i32) {
    use std::fmt::Write;
    let mut text = Digits::default();
    let _ = write!(text, "{v:.11e}");
    let (shortest, exponent) = digits_of(std::str::from_utf8(text.as_slice()).unwrap_or("0"));
    let mut digits = [b'0'; 12];
    let n = shortest.len().min(12);
    digits[..n].copy_from_slice(&shortest.as_slice()[..n]);
    (digits, exponent)
}

/// Digits on the stack: a double's shortest form or `{:.11e}` is at most 24 bytes.
#[derive(Default)]
struct Digits {
    bytes: [u8; 32],
    len: usize,
}

impl Digits {
    fn push(&mut self, c: u8) {
        if self.len < self.bytes.len() {
            self.bytes[self.len] = c;
            self.len += 1;
        }
    }

    fn len(&self) -> usize {
        self.len
    }

    fn as_slice(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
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
/// behind), or to standard output. Rows are formatted and written on a thread of their
/// own, while the solver goes on; a bounded queue keeps memory flat.
pub struct CsvWriter {
    rows: Option<SyncSender<(f64, Vec<f64>)>>,
    /// Rows the writer is done with, to be filled again (no allocation per row, and
    /// none freed on the other thread).
    spare: Receiver<Vec<f64>>,
    worker: Option<JoinHandle<io::Result<()>>>,
    /// The temporary file and the target it becomes.
    rename: Option<(PathBuf, PathBuf)>,
    /// The first write that failed; the run stops there.
    pub error: Option<io::Error>,
    /// Set by [`CsvWriter::finish`]: only a finished run's last buffer is written, so a
    /// run that fails early prints nothing on standard output.
    finished: Arc<AtomicBool>,
}

/// At most this many bytes of rows wait for the writer.
const QUEUED_BYTES: usize = 4 << 20;

impl CsvWriter {
    /// Starts the file (or standard output) with its header, `time,<names…>`.
    pub fn create(path: Option<&Path>, names: &[String]) -> io::Result<CsvWriter> {
        let (file, rename) = super::open_target(path)?;
        let mut out = BufWriter::with_capacity(1 << 16, file);
        let header = header(names);
        let capacity = (QUEUED_BYTES / (8 * (names.len() + 1))).clamp(2, 1024);
        let (rows, queue) = sync_channel::<(f64, Vec<f64>)>(capacity);
        let (done, spare) = sync_channel::<Vec<f64>>(capacity + 1);
        let finished = Arc::new(AtomicBool::new(false));
        let finishing = finished.clone();
        let worker = std::thread::Builder::new()
            .name("csv".into())
            .spawn(move || {
                out.write_all(header.as_bytes())?;
                let mut line = String::new();
                for (time, values) in queue {
                    line.clear();
                    push_value(&mut line, time);
                    for v in &values {
                        line.push(',');
                        push_value(&mut line, *v);
                    }
                    line.push('\n');
                    out.write_all(line.as_bytes())?;
                    let _ = done.try_send(values);
                }
                if finishing.load(Ordering::Acquire) {
                    out.flush()
                } else {
                    // What is still buffered is dropped unwritten.
                    drop(out.into_parts());
                    Ok(())
                }
            })?;
        Ok(CsvWriter {
            rows: Some(rows),
            spare,
            worker: Some(worker),
            rename,
            error: None,
            finished,
        })
    }

    /// Queues one row; `false` once a write has failed.
    pub fn row(&mut self, time: f64, values: &[f64]) -> bool {
        let mut row = self.spare.try_recv().unwrap_or_default();
        row.clear();
        row.extend_from_slice(values);
        let sent = self
            .rows
            .as_ref()
            .is_some_and(|r| r.send((time, row)).is_ok());
        if !sent {
            // The writer stopped: at its first failed write.
            self.join();
        }
        sent
    }

    /// Waits for the writer; what it failed at becomes [`CsvWriter::error`].
    fn join(&mut self) {
        self.rows = None;
        let outcome = self.worker.take().map(|w| {
            w.join()
                .unwrap_or_else(|_| Err(io::Error::other("the CSV writer stopped")))
        });
        if let Some(Err(e)) = outcome {
            self.error.get_or_insert(e);
        }
    }

    /// Writes what is queued, flushes, and gives the file its name.
    pub fn finish(mut self) -> io::Result<()> {
        self.finished.store(true, Ordering::Release);
        self.join();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        super::settle(self.rename.take(), true)
    }
}

impl Drop for CsvWriter {
    /// Not finished: the temporary file goes, once the writer has let go of it.
    fn drop(&mut self) {
        self.join();
        let _ = super::settle(self.rename.take(), false);
    }
}

/// `time,<names…>` and its line's end; `time` alone for a run without columns.
fn header(names: &[String]) -> String {
    let mut out = String::from("time");
    for n in names {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    out
}

/// `time,<names…>` then one row per output time.
pub fn trajectory_csv(t: &Trajectory) -> String {
    let mut out = header(&t.names);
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
