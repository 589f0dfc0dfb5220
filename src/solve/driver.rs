//! The integration loop both solvers share: output times, events, modes held between
//! them, `stop when`, and relations that start on their edge.

use super::system::HybridSystem;
use super::{Event, Failure, LimitRecord, Run, Settings, Stats};

/// Where one call to the solver got to.
pub struct Step {
    pub time: f64,
    /// Some event function crossed zero at `time`.
    pub root: bool,
}

/// One solver (CVODE or IDA) as the loop drives it.
pub trait Stepper {
    fn system(&mut self) -> &mut dyn HybridSystem;
    /// `y = [x, z]` at the last step.
    fn y(&self) -> &[f64];
    /// Integrates towards `tout`; with `one_step`, returns after one internal step.
    fn advance(&mut self, tout: f64, one_step: bool) -> Result<Step, Failure>;
    /// Which event functions crossed zero at the last root, and in which direction.
    fn roots(&mut self, found: &mut [i32]);
    /// Where the last internal step began.
    fn step_start(&self) -> f64;
    /// `y(t)` from the solver's interpolant, for `t` within the last step (`y` has the
    /// problem's length); false where it cannot.
    fn interpolate(&mut self, t: f64, y: &mut [f64]) -> bool;
    /// Restarts at `t` from the current `y` after the modes changed.
    fn restart(&mut self, t: f64) -> Result<(), Failure>;
    fn set_stop_time(&mut self, t: f64) -> Result<(), Failure>;
    fn stats(&self) -> Stats;
    /// Replaces `y` (before a restart).
    fn set_y(&mut self, y: &[f64]);
}

/// Runs `stepper` over the output times, calling `record(t, row)` with the states and
/// outputs at every output time and at a stop; `record` answering `false` ends the run
/// there (it is then [`Run::interrupted`]).
pub fn drive(
    stepper: &mut dyn Stepper,
    settings: &Settings,
    record: &mut dyn FnMut(f64, &[f64]) -> bool,
) -> Result<Run, Failure> {
    let (n, outputs) = (stepper.system().n(), stepper.system().output_count());
    let mut row = vec![0.0; n + outputs];
    // The state, copied out of the solver (which the system's calls borrow), reused.
    let mut state = Vec::new();
    let mut emit =
        |stepper: &mut dyn Stepper, t: f64, record: &mut dyn FnMut(f64, &[f64]) -> bool| {
            state.clear();
            state.extend_from_slice(stepper.y());
            row[..n].copy_from_slice(&state[..n]);
            stepper.system().outputs(t, &state, &mut row[n..]);
            record(t, &row)
        };
    let mut run = Run::default();
    let start = settings.start;
    stepper.system().watch_peaks(settings.stop - start);
    if !emit(stepper, start, record) {
        run.interrupted = Some(start);
        return Ok(run);
    }
    let y0 = stepper.y().to_vec();
    let mut limits = Limits::new(stepper.system().limit_count());
    let failed = limits.check(stepper.system(), start, &y0);
    if stepper.system().stopped(start, &y0) || (failed && settings.stop_on_limit) {
        run.limits = limits.records;
        run.stopped = Some(start);
        return Ok(run);
    }
    let mut found = vec![0; stepper.system().event_count()];
    // Corners of inputs in time, strictly inside the run: the solver stops at each.
    let breaks: Vec<f64> = stepper
        .system()
        .breakpoints()
        .iter()
        .copied()
        .filter(|&b| b > start && b < settings.stop)
        .collect();
    let mut next_break = 0;
    let limit = |next: usize| breaks.get(next).copied().unwrap_or(settings.stop);
    // A restart sets the solver's counters back to zero: the run's total is kept here.
    let mut counted = Stats::default();
    let mut restart = |stepper: &mut dyn Stepper, t: f64| -> Result<(), Failure> {
        counted = counted + stepper.stats();
        stepper.restart(t)
    };
    if !breaks.is_empty() {
        stepper.set_stop_time(limit(0))?;
    }
    // A relation that starts exactly on its edge (a cable at zero stretch) is watched one
    // internal step at a time until it leaves it: the solver sees no sign change there.
    let mut on_edge = stepper.system().on_edge(start, &y0);
    let mut chatter = Chatter::new(settings);
    let mut y = Vec::new();
    for tout in settings.output_times().into_iter().skip(1) {
        loop {
            let corner = limit(next_break);
            if on_edge {
                stepper.set_stop_time(tout.min(corner))?;
            }
            let step = stepper
                .advance(tout.min(corner), on_edge)
                .map_err(|f| naming_gap(stepper, f))?;
            let mut t = step.time;
            y.clear();
            y.extend_from_slice(stepper.y());
            let mut changed = false;
            if step.root {
                stepper.roots(&mut found);
                let relations = stepper.system().relation_count();
                if let Some((k, at, direction)) =
                    stepped_over(stepper, &found[relations..], t, &mut y)
                {
                    // Back to where the relation first changed; the roots after it are
                    // found again from there.
                    t = at;
                    stepper.set_y(&y);
                    let value = stepper.system().cross(k, direction);
                    run.events.push(Event {
                        time: t,
                        relation: k,
                        value,
                    });
                    changed = true;
                } else {
                    for (k, &direction) in found[..relations]
                        .iter()
                        .enumerate()
                        .filter(|(_, d)| **d != 0)
                    {
                        let value = stepper.system().cross(k, f64::from(direction));
                        run.events.push(Event {
                            time: t,
                            relation: k,
                            value,
                        });
                        changed = true;
                    }
                }
            }
            // A relation may also have changed without a sign change the solver could see.
            for (k, value) in stepper.system().resync_modes(t, &y) {
                run.events.push(Event {
                    time: t,
                    relation: k,
                    value,
                });
                changed = true;
            }
            if changed {
                if let Some(failure) = chatter.event(t, &run.events, stepper.system()) {
                    return Err(failure);
                }
                if stepper.system().after_modes_changed(t, &mut y) {
                    stepper.set_y(&y);
                }
            }
            if next_break < breaks.len() && t >= corner {
                // At an input's corner: start afresh from here, and aim at the next one.
                next_break += 1;
                changed = true;
                if !on_edge {
                    stepper.set_stop_time(limit(next_break))?;
                }
            }
            if on_edge && !stepper.system().on_edge(t, &y) {
                on_edge = false;
                stepper.set_stop_time(limit(next_break))?;
            }
            let failed = limits.check(stepper.system(), t, &y);
            if stepper.system().stopped(t, &y) || (failed && settings.stop_on_limit) {
                if !emit(stepper, t, record) {
                    run.interrupted = Some(t);
                }
                run.stopped = Some(t);
                run.stats = counted + stepper.stats();
                run.limits = limits.records;
                return Ok(run);
            }
            if changed {
                restart(stepper, t)?;
            }
            // An event on the output time itself leaves nothing to integrate to it.
            let at_tout = (tout - t).abs() <= 1e-12 * tout.abs().max(1.0);
            if (!step.root && t >= tout) || at_tout {
                if !emit(stepper, tout, record) {
                    run.interrupted = Some(tout);
                    run.stats = counted + stepper.stats();
                    run.limits = limits.records;
                    return Ok(run);
                }
                break;
            }
        }
    }
    run.stats = counted + stepper.stats();
    run.limits = limits.records;
    Ok(run)
}

/// A failure where a gap was not a number says which relation's, if it still is one at
/// the solver's state.
fn naming_gap(stepper: &mut dyn Stepper, mut failure: Failure) -> Failure {
    if failure.cause != super::sundials::ROOT_FAILED || !failure.time.is_finite() {
        return failure;
    }
    let y = stepper.y().to_vec();
    let system = stepper.system();
    let mut gaps = vec![0.0; system.event_count()];
    system.gaps(failure.time, &y, &mut gaps);
    let Some(e) = gaps.iter().position(|g| g.is_nan()) else {
        return failure;
    };
    let relations = system.relation_count();
    let (k, what) = match e.checked_sub(relations) {
        None => (e, "the condition"),
        Some(j) => (system.peaked(j), "the rate in time of the condition"),
    };
    failure.cause = format!(
        "{what} `{}` is not a number here (a division by zero, or a function outside its domain)",
        system.relation(k)
    );
    failure
}

/// At a stop where some watched gap peaked (`peaks`, one per slope root): the first
/// relation whose gap went across zero within the last step and came back unseen by the
/// root finder (it disagrees with its mode at the peak), the time it first crossed, found
/// by bisection on the solver's interpolant, and the direction. `y` becomes the state
/// then.
fn stepped_over(
    stepper: &mut dyn Stepper,
    peaks: &[i32],
    t: f64,
    y: &mut Vec<f64>,
) -> Option<(usize, f64, f64)> {
    let mut first: Option<(usize, f64, Vec<f64>, f64)> = None;
    for j in (0..peaks.len()).filter(|&j| peaks[j] != 0) {
        let k = stepper.system().peaked(j);
        if !stepper.system().disagrees(k, t, y) {
            continue;
        }
        let mut a = stepper.step_start();
        let mut at = y.clone();
        if !(a < t && stepper.interpolate(a, &mut at)) {
            continue;
        }
        let (ga, gb) = (
            stepper.system().gap(k, a, &at),
            stepper.system().gap(k, t, y),
        );
        // Of opposite signs (NaN is not).
        if (ga * gb).partial_cmp(&0.0) != Some(std::cmp::Ordering::Less) {
            continue;
        }
        let (mut b, mut yb) = (t, y.clone());
        loop {
            let m = 0.5 * (a + b);
            if m <= a || m >= b || !stepper.interpolate(m, &mut at) {
                break;
            }
            if stepper.system().gap(k, m, &at) * ga > 0.0 {
                a = m;
            } else {
                b = m;
                yb.copy_from_slice(&at);
            }
        }
        if first.as_ref().is_none_or(|f| b < f.1) {
            first = Some((k, b, yb, gb.signum()));
        }
    }
    let (k, at, state, direction) = first?;
    *y = state;
    Some((k, at, direction))
}

/// The limits watched over a run.
struct Limits {
    records: Vec<LimitRecord>,
    values: Vec<f64>,
}

impl Limits {
    fn new(count: usize) -> Limits {
        Limits {
            records: vec![LimitRecord::default(); count],
            values: vec![0.0; 2 * count],
        }
    }

    /// Looks at every limit at `t`: whether one of the model's fails here for the first
    /// time.
    fn check(&mut self, system: &mut dyn HybridSystem, t: f64, y: &[f64]) -> bool {
        if self.records.is_empty() {
            return false;
        }
        system.limits(t, y, &mut self.values);
        let count = self.records.len();
        let asserts = system.assert_count();
        let mut newly = false;
        for (k, r) in self.records.iter_mut().enumerate() {
            let (holds, margin) = (self.values[k] != 0.0, self.values[count + k]);
            if !holds && r.failed.is_none() {
                r.failed = Some(t);
                newly |= k < asserts;
            }
            if margin < r.worst || r.worst_time.is_nan() {
                r.worst = margin;
                r.worst_time = t;
            }
        }
        newly
    }
}

/// Events this many, all within [`CHATTER_SPAN`] of the run, are a law switching back and
/// forth on its edge (a sliding mode) or a Zeno run: no step can get past them.
const CHATTER_EVENTS: usize = 500;
const CHATTER_SPAN: f64 = 1e-6;

/// Watches the times of the last events for chattering.
struct Chatter {
    times: std::collections::VecDeque<f64>,
    window: f64,
}

impl Chatter {
    fn new(settings: &Settings) -> Chatter {
        Chatter {
            times: std::collections::VecDeque::with_capacity(CHATTER_EVENTS),
            window: CHATTER_SPAN * (settings.stop - settings.start),
        }
    }

    /// Records an event at `t`; a failure when the last events crowd into a vanishing
    /// interval.
    fn event(&mut self, t: f64, events: &[Event], system: &dyn HybridSystem) -> Option<Failure> {
        if self.times.len() == CHATTER_EVENTS {
            self.times.pop_front();
        }
        self.times.push_back(t);
        let first = *self.times.front()?;
        if self.times.len() < CHATTER_EVENTS || t - first > self.window {
            return None;
        }
        // The relation that switched most among the last events.
        let mut counts = vec![0usize; system.event_count()];
        for e in events.iter().rev().take(CHATTER_EVENTS) {
            counts[e.relation] += 1;
        }
        let culprit = (0..counts.len()).max_by_key(|&k| counts[k]).unwrap_or(0);
        let relation = if counts.is_empty() {
            "a condition".to_string()
        } else {
            format!("`{}`", system.relation(culprit))
        };
        Some(Failure {
            time: first,
            step: 0.0,
            flag: "chattering".to_string(),
            cause: format!(
                "{relation} switched {CHATTER_EVENTS} times between t = {} and t = {}: the law switches back and forth on its edge (a sliding mode) or the events pile up (Zeno), and no step gets past them; smooth the switch (for example `tanh(x/eps)` for `sign(x)`), give it a hysteresis, or end the run there with `stop when`",
                crate::symbolic::format_number(first),
                crate::symbolic::format_number(t)
            ),
            state: None,
            residual: None,
            point: None,
        })
    }
}
