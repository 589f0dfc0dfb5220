//! The integration loop both solvers share: output times, events, modes held between
//! them, `stop when`, and relations that start on their edge.

use super::{Event, Failure, Run, Settings, Stats};
use crate::compile::Program;

/// Where one call to the solver got to.
pub struct Step {
    pub time: f64,
    /// Some event function crossed zero at `time`.
    pub root: bool,
}

/// One solver (CVODE or IDA) as the loop drives it.
pub trait Stepper {
    fn program(&mut self) -> &mut Program;
    /// `y = [x, z]` at the last step.
    fn y(&self) -> &[f64];
    /// Integrates towards `tout`; with `one_step`, returns after one internal step.
    fn advance(&mut self, tout: f64, one_step: bool) -> Result<Step, Failure>;
    /// Which event functions crossed zero at the last root, and in which direction.
    fn roots(&mut self, found: &mut [i32]);
    /// Restarts at `t` from the current `y` after the modes changed.
    fn restart(&mut self, t: f64) -> Result<(), Failure>;
    fn set_stop_time(&mut self, t: f64) -> Result<(), Failure>;
    fn stats(&self) -> Stats;
}

/// Runs `stepper` over the output times, calling `record(t, row)` with the states and
/// outputs at every output time and at a stop.
pub fn drive(
    stepper: &mut dyn Stepper,
    settings: &Settings,
    record: &mut dyn FnMut(f64, &[f64]),
) -> Result<Run, Failure> {
    let (n, outputs) = (stepper.program().n, stepper.program().output_count());
    let mut row = vec![0.0; n + outputs];
    let mut emit = |stepper: &mut dyn Stepper, t: f64, record: &mut dyn FnMut(f64, &[f64])| {
        let y = stepper.y().to_vec();
        row[..n].copy_from_slice(&y[..n]);
        stepper.program().outputs(t, &y, &mut row[n..]);
        record(t, &row);
    };
    let mut run = Run::default();
    let start = settings.start;
    emit(stepper, start, record);
    let y0 = stepper.y().to_vec();
    if stepper.program().stopped(start, &y0) {
        run.stopped = Some(start);
        return Ok(run);
    }
    let mut found = vec![0; stepper.program().event_count()];
    // A relation that starts exactly on its edge (a cable at zero stretch) is watched one
    // internal step at a time until it leaves it: the solver sees no sign change there.
    let mut on_edge = stepper.program().on_edge(start, &y0);
    for tout in settings.output_times().into_iter().skip(1) {
        loop {
            if on_edge {
                stepper.set_stop_time(tout)?;
            }
            let step = stepper.advance(tout, on_edge)?;
            let t = step.time;
            let y = stepper.y().to_vec();
            let mut changed = false;
            if step.root {
                stepper.roots(&mut found);
                for (k, &direction) in found.iter().enumerate().filter(|(_, d)| **d != 0) {
                    let value = stepper.program().cross(k, f64::from(direction));
                    run.events.push(Event {
                        time: t,
                        relation: k,
                        value,
                    });
                }
                changed = true;
            }
            // A relation may also have changed without a sign change the solver could see.
            for (k, value) in stepper.program().resync_modes(t, &y) {
                run.events.push(Event {
                    time: t,
                    relation: k,
                    value,
                });
                changed = true;
            }
            if on_edge && !stepper.program().on_edge(t, &y) {
                on_edge = false;
                stepper.set_stop_time(settings.stop)?;
            }
            if stepper.program().stopped(t, &y) {
                emit(stepper, t, record);
                run.stopped = Some(t);
                run.stats = stepper.stats();
                return Ok(run);
            }
            if changed {
                stepper.restart(t)?;
            }
            // An event on the output time itself leaves nothing to integrate to it.
            let at_tout = (tout - t).abs() <= 1e-12 * tout.abs().max(1.0);
            if (!step.root && t >= tout) || at_tout {
                emit(stepper, tout, record);
                break;
            }
        }
    }
    run.stats = stepper.stats();
    Ok(run)
}
