//! A model with nothing to integrate (sources and resistors, outputs of time) run on one
//! variable that stands still, so that the driver finds where its relations switch,
//! where a `stop when` holds and where a limit fails in time as it does for any model:
//! its outputs at each output time are read in the modes that hold there.

use super::driver;
use super::system::{DaeSystem, HybridSystem, OdeSystem};
use super::{cvode, sundials, Failure, Matrix, Run, Settings};

/// `system` (of no variables) with a variable `c`, `c' = 0`, in front of its own.
struct Clock<'s, S> {
    system: &'s mut S,
}

/// The wrapped system's variables: `y` without the clock's.
fn own(y: &[f64]) -> &[f64] {
    y.get(1..).unwrap_or(&[])
}

impl<S: HybridSystem> OdeSystem for Clock<'_, S> {
    fn n(&self) -> usize {
        1
    }

    fn rhs(&mut self, _t: f64, _y: &[f64], out: &mut [f64]) -> Option<usize> {
        out.iter_mut().for_each(|v| *v = 0.0);
        None
    }

    fn jacobian(&mut self, _t: f64, _y: &[f64], set: &mut dyn FnMut(usize, usize, f64)) {
        set(0, 0, 0.0);
    }

    fn event_count(&self) -> usize {
        self.system.event_count()
    }

    fn gaps(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.system.gaps(t, own(y), out);
    }
}

impl<S: HybridSystem> DaeSystem for Clock<'_, S> {
    fn m(&self) -> usize {
        0
    }

    fn residuals(&mut self, _t: f64, _y: &[f64], _out: &mut [f64]) -> Option<usize> {
        None
    }

    fn residual_jacobian(&mut self, _t: f64, _y: &[f64], _set: &mut dyn FnMut(usize, usize, f64)) {}

    fn gaps_along(&mut self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.system.gaps_along(t, own(y), own(yp), out);
    }
}

impl<S: HybridSystem> HybridSystem for Clock<'_, S> {
    fn output_count(&self) -> usize {
        self.system.output_count()
    }

    fn outputs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.system.outputs(t, own(y), out);
    }

    fn stopped(&mut self, t: f64, y: &[f64]) -> bool {
        self.system.stopped(t, own(y))
    }

    fn limit_count(&self) -> usize {
        self.system.limit_count()
    }

    fn assert_count(&self) -> usize {
        self.system.assert_count()
    }

    fn limits(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.system.limits(t, own(y), out);
    }

    fn cross(&mut self, k: usize, direction: f64) -> bool {
        self.system.cross(k, direction)
    }

    fn resync_modes(&mut self, t: f64, y: &[f64]) -> Vec<(usize, bool)> {
        self.system.resync_modes(t, own(y))
    }

    fn on_edge(&mut self, t: f64, y: &[f64]) -> bool {
        self.system.on_edge(t, own(y))
    }

    fn breakpoints(&self) -> &[f64] {
        self.system.breakpoints()
    }

    fn relation(&self, k: usize) -> &str {
        self.system.relation(k)
    }

    fn relation_count(&self) -> usize {
        self.system.relation_count()
    }

    fn peaked(&self, j: usize) -> usize {
        self.system.peaked(j)
    }

    fn gap(&mut self, k: usize, t: f64, y: &[f64]) -> f64 {
        self.system.gap(k, t, own(y))
    }

    fn disagrees(&mut self, k: usize, t: f64, y: &[f64]) -> bool {
        self.system.disagrees(k, t, own(y))
    }

    fn watch_peaks(&mut self, span: f64) {
        self.system.watch_peaks(span);
    }

    fn after_modes_changed(&mut self, t: f64, y: &mut [f64]) -> bool {
        match y.get_mut(1..) {
            Some(own) => self.system.after_modes_changed(t, own),
            None => false,
        }
    }
}

/// Runs `system`, which has no variables and whose modes are set for the start, on the
/// clock: `record(t, row)` gets its outputs at each output time, at each event that
/// stops the run, as [`super::run`] gives a model's. No step is longer than the output
/// interval, which costs nothing here and keeps every switch between two output times in
/// the root finder's sight.
/// The solver a run without variables names: its clock's steps are no integration.
pub const NOTHING_TO_INTEGRATE: &str = "nothing to integrate";

pub(super) fn run_on_clock<S: HybridSystem>(
    system: &mut S,
    settings: &Settings,
    record: &mut dyn FnMut(f64, &[f64]) -> bool,
) -> Result<Run, Failure> {
    let _flush = sundials::FlushSubnormals::new();
    let interval = settings.interval;
    let settings = Settings {
        max_step: match settings.max_step {
            _ if !(interval > 0.0 && interval.is_finite()) => settings.max_step,
            Some(h) => Some(h.min(interval)),
            None => Some(interval),
        },
        ..settings.clone()
    };
    let mut clock = Clock { system };
    let mut stepper = cvode::Cvode::new(&mut clock, &[0.0], &settings, Matrix::Dense)?;
    let mut run = driver::drive(&mut stepper, &settings, &mut |t, row| record(t, own(row)))?;
    run.solver = NOTHING_TO_INTEGRATE.to_string();
    Ok(run)
}
