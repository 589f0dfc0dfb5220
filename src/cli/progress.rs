//! A progress bar on standard error for runs that take more than a second, only on a
//! terminal (indicatif).

use crate::pipeline::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a run goes before its bar is drawn: a quick run shows none.
const DELAY: Duration = Duration::from_secs(1);

/// The bar behind a run's [`Progress`], hidden until the run has taken [`DELAY`]; cleared
/// when dropped.
pub struct Bar(Option<ProgressBar>);

impl Bar {
    /// A bar, unless `quiet` or standard error is not a terminal.
    pub fn new(quiet: bool) -> Bar {
        if quiet || !std::io::stderr().is_terminal() {
            return Bar(None);
        }
        let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {percent:>3}%  {elapsed} (about {eta} left)")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Bar(Some(bar))
    }

    /// What the run tells: its fraction done.
    pub fn progress(&self) -> Progress {
        let Some(bar) = self.0.clone() else {
            return Progress(None);
        };
        let started = Instant::now();
        let shown = std::sync::atomic::AtomicBool::new(false);
        Progress(Some(Arc::new(move |done: f64| {
            use std::sync::atomic::Ordering::Relaxed;
            if !shown.load(Relaxed) && started.elapsed() >= DELAY {
                shown.store(true, Relaxed);
                bar.set_draw_target(ProgressDrawTarget::stderr());
            }
            bar.set_position((done.clamp(0.0, 1.0) * 1000.0) as u64);
        })))
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}
