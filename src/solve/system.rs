//! What the integrators and their driver ask of a model, as traits: an ODE for CVODE, a
//! DAE for IDA, and the hybrid parts (outputs, modes, stops, inputs' corners) for the
//! driver. A compiled [`Program`] is the model's implementation; a benchmark's
//! hand-written equations implement [`OdeSystem`] alone.

use super::newton::settle;
use crate::compile::{Program, RESTING_SLOPE};

/// `der(y) = f(t, y)`, its Jacobian and its event functions.
pub trait OdeSystem {
    fn n(&self) -> usize;
    /// Writes `f(t, y)`; returns the first component that is not finite.
    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize>;
    /// Calls `set(row, column, value)` for the non-zero entries of `∂f/∂y`.
    fn jacobian(&mut self, t: f64, y: &[f64], set: &mut dyn FnMut(usize, usize, f64));
    fn event_count(&self) -> usize {
        0
    }
    fn gaps(&mut self, _t: f64, _y: &[f64], _out: &mut [f64]) {}
}

/// An ODE in the states with algebraic variables after them: `y = [x, z]`,
/// `x' = f(t, y)`, `0 = g(t, y)`.
pub trait DaeSystem: OdeSystem {
    /// How many algebraic variables.
    fn m(&self) -> usize;
    fn width(&self) -> usize {
        self.n() + self.m()
    }
    /// Writes `g(t, y)`; returns the first residual that is not finite.
    fn residuals(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize>;
    /// Calls `set(row, column, value)` for the non-zero entries of `∂g/∂y`.
    fn residual_jacobian(&mut self, t: f64, y: &[f64], set: &mut dyn FnMut(usize, usize, f64));
    /// The event functions where the solver also has `yp`, the derivative of every
    /// variable (the algebraic ones' too).
    fn gaps_along(&mut self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]);
}

/// What the driver needs besides the equations: outputs, the modes of relations, `stop
/// when` and where inputs have corners in time.
pub trait HybridSystem: DaeSystem {
    fn output_count(&self) -> usize;
    fn outputs(&mut self, t: f64, y: &[f64], out: &mut [f64]);
    /// Whether a `stop when` condition holds.
    fn stopped(&mut self, t: f64, y: &[f64]) -> bool;
    fn limit_count(&self) -> usize;
    /// How many of the limits, first, may stop the run (the model's `assert`s).
    fn assert_count(&self) -> usize;
    /// Each limit's condition (1 holds, 0 fails), then each one's margin.
    fn limits(&mut self, t: f64, y: &[f64], out: &mut [f64]);
    /// Relation `k` crossed zero in `direction` (±1): its new mode.
    fn cross(&mut self, k: usize, direction: f64) -> bool;
    /// Brings modes that disagree with the state back in line; those that changed.
    fn resync_modes(&mut self, t: f64, y: &[f64]) -> Vec<(usize, bool)>;
    /// Whether some relation sits exactly on its edge.
    fn on_edge(&mut self, t: f64, y: &[f64]) -> bool;
    /// Where inputs have corners in time, in increasing order.
    fn breakpoints(&self) -> &[f64];
    /// What relation `k` says, for messages.
    fn relation(&self, k: usize) -> &str;
    // The peaks' methods have no defaults: a system that wraps another and forgets one
    // steps over what the other watches (sensitivity runs once did).
    /// How many of the event functions are relations; event function
    /// `relation_count() + j` is the slope in time of relation `peaked(j)`'s gap.
    fn relation_count(&self) -> usize;
    fn peaked(&self, j: usize) -> usize;
    /// Relation `k`'s gap at `(t, y)`.
    fn gap(&mut self, k: usize, t: f64, y: &[f64]) -> f64;
    /// Whether relation `k` at `(t, y)` disagrees with its mode.
    fn disagrees(&mut self, k: usize, t: f64, y: &[f64]) -> bool;
    /// Before a run of `span`: which peaks to watch.
    fn watch_peaks(&mut self, span: f64);
    /// After relations changed their modes at an event at `t`: whether the system changed
    /// `y` (a sensitivity jumps where the right-hand side does).
    fn after_modes_changed(&mut self, _t: f64, _y: &mut [f64]) -> bool {
        false
    }
}

impl OdeSystem for Program {
    fn n(&self) -> usize {
        self.n
    }

    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        Program::rhs(self, t, y, out)
    }

    fn jacobian(&mut self, t: f64, y: &[f64], set: &mut dyn FnMut(usize, usize, f64)) {
        Program::jacobian(self, t, y, set)
    }

    /// The relations, then the slopes of those whose peaks are watched.
    fn event_count(&self) -> usize {
        Program::event_count(self) + self.slope_relations().len()
    }

    fn gaps(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        let (gaps, slopes) = out.split_at_mut(Program::event_count(self));
        Program::gaps(self, t, y, gaps);
        Program::slopes(self, t, y, slopes);
    }
}

impl DaeSystem for Program {
    fn m(&self) -> usize {
        self.m
    }

    fn residuals(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        Program::residuals(self, t, y, out)
    }

    fn residual_jacobian(&mut self, t: f64, y: &[f64], set: &mut dyn FnMut(usize, usize, f64)) {
        Program::residual_jacobian(self, t, y, set)
    }

    /// IDA's `y` holds the algebraic variables only roughly (they are outside its error
    /// test, and off by a tenth of a volt on a diode's crest between steps): the gaps read
    /// them settled at the states. The slopes of gaps that read them are differences of
    /// the gaps between there and a moment later along the states' rates, settled again
    /// (IDA's `yp` of an algebraic variable lags by about a step).
    fn gaps_along(&mut self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let relations = Program::event_count(self);
        let (gaps, slopes) = out.split_at_mut(relations);
        let mut now = y.to_vec();
        if self.m > 0 && settle(self, t, &mut now).is_err() {
            now.copy_from_slice(y);
        }
        Program::gaps(self, t, &now, gaps);
        Program::slopes(self, t, &now, slopes);
        if self.slopes_along().next().is_none() {
            return;
        }
        // A step in time small against any time scale a solver resolves, and large
        // enough for the difference to keep its digits above the settling's 1e-12.
        let h = 1e-8 * t.abs().max(1.0);
        let mut ahead: Vec<f64> = now.iter().zip(yp).map(|(v, d)| v + h * d).collect();
        if settle(self, t + h, &mut ahead).is_err() {
            return;
        }
        let mut after = vec![0.0; relations];
        Program::gaps(self, t + h, &ahead, &mut after);
        let along: Vec<(usize, usize)> = self.slopes_along().collect();
        for (j, k) in along {
            let rate = (after[k] - gaps[k]) / h;
            slopes[j] = if rate == 0.0 { RESTING_SLOPE } else { rate };
        }
    }
}

impl HybridSystem for Program {
    fn output_count(&self) -> usize {
        Program::output_count(self)
    }

    fn outputs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        Program::outputs(self, t, y, out)
    }

    fn stopped(&mut self, t: f64, y: &[f64]) -> bool {
        Program::stopped(self, t, y)
    }

    fn limit_count(&self) -> usize {
        Program::limit_count(self)
    }

    fn assert_count(&self) -> usize {
        Program::assert_count(self)
    }

    fn limits(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        Program::limits(self, t, y, out)
    }

    fn cross(&mut self, k: usize, direction: f64) -> bool {
        Program::cross(self, k, direction)
    }

    fn relation_count(&self) -> usize {
        Program::event_count(self)
    }

    fn peaked(&self, j: usize) -> usize {
        self.slope_relations()[j]
    }

    fn gap(&mut self, k: usize, t: f64, y: &[f64]) -> f64 {
        Program::gap(self, k, t, y)
    }

    fn disagrees(&mut self, k: usize, t: f64, y: &[f64]) -> bool {
        Program::disagrees(self, k, t, y)
    }

    fn watch_peaks(&mut self, span: f64) {
        Program::watch_peaks(self, span)
    }

    fn resync_modes(&mut self, t: f64, y: &[f64]) -> Vec<(usize, bool)> {
        Program::resync_modes(self, t, y)
    }

    fn on_edge(&mut self, t: f64, y: &[f64]) -> bool {
        Program::on_edge(self, t, y)
    }

    fn breakpoints(&self) -> &[f64] {
        Program::breakpoints(self)
    }

    fn relation(&self, k: usize) -> &str {
        Program::relation(self, k)
    }
}
