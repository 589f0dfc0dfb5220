//! Numeric programs for the solver: right-hand sides, algebraic residuals, their analytic
//! Jacobians, outputs, event functions and stop conditions, with every parameter folded
//! in. They read `y` — the n states, then the m algebraic variables of a DAE — time from
//! one slot, and each relation (`q > 0`) from a mode slot that holds still between
//! events, so the solver integrates smooth pieces.

mod c;
mod ordering;
mod schedule;
mod tape;

pub use c::{c_number, c_string, C_PRELUDE};

pub use ordering::{bandwidths, reverse_cuthill_mckee};
pub use tape::Tape;

use crate::symbolic::{
    diff, simplify, simplify_substituted, solve_linear, CmpOp, Expr, Func, Printer, Sym,
};
use rustc_hash::FxHashMap as HashMap;
use std::collections::BTreeMap;

/// A relation whose truth is frozen between events.
#[derive(Clone, Debug)]
struct Relation {
    op: CmpOp,
    label: String,
}

/// Non-zero entries of a sparse matrix: their (row, column) positions and a tape of
/// their values, in the same order.
#[derive(Clone, Debug)]
struct Entries {
    positions: Vec<(usize, usize)>,
    values: Tape,
}

/// `der(x) = f(t, x, z)`, `0 = g(t, x, z)`, their Jacobians in `y = [x, z]`, outputs,
/// events and stop conditions, compiled to tapes.
#[derive(Clone, Debug)]
pub struct Program {
    /// Differential variables (states).
    pub n: usize,
    /// Algebraic variables.
    pub m: usize,
    rhs: Tape,
    residuals: Tape,
    /// `∂f/∂y` and `∂g/∂y`.
    jacobian: Entries,
    residual_jacobian: Entries,
    outputs: Tape,
    stops: Tape,
    /// Each limit's condition, then each one's margin.
    limits: Tape,
    /// How many of the limits are the model's `assert`s.
    asserts: usize,
    relations: Vec<Relation>,
    /// Each relation's `a - b` of `a op b`: the event functions.
    gaps: Tape,
    /// Each relation itself, for checking the mode against the state.
    live: Tape,
    /// `[x…, z…, t, mode…]`, reused between calls.
    slots: Vec<f64>,
    /// Times, known before the run, where an input read from a table in time kinks or
    /// jumps: the solver stops and restarts at each, so that no input is stepped over.
    breakpoints: Vec<f64>,
    /// Each table read at `a·time + c`: its points, and `a`, `c` in `corners`.
    corner_tables: Vec<Vec<f64>>,
    corners: Tape,
    /// For each relation with a sine, cosine or tangent of `a·time + …` in it, `a`
    /// (in `rates`, one per entry): how fast it can switch.
    rate_relations: Vec<usize>,
    rates: Tape,
    /// The relations in time alone (`time < ton`), and for each, the time it switches
    /// and the rate of its gap (in `crossings`, two per relation).
    time_relations: Vec<usize>,
    crossings: Tape,
    /// The relation that can switch fastest and the time between its switches, for
    /// these parameters.
    fastest: Option<(usize, f64)>,
    /// For each relation whose gap varies in time of itself (an input's sine, a ramp),
    /// the gap's rate along the trajectory (in `slopes`): where it is zero the gap peaks,
    /// and a gap that peaked across zero within one step changed and changed back
    /// without a sign change at either end.
    slope_relations: Vec<usize>,
    slopes: Tape,
    /// The slopes (their places in `slopes`) of gaps that read algebraic variables: their
    /// rate needs the algebraic variables' too, which only the DAE solver finds
    /// ([`Program::slopes_along`]); the tape gives 1 for them.
    along: Vec<usize>,
    /// Whether each slope is watched over this run: not where its relation switches so
    /// fast (a sine of time) that following every switch would take too long
    /// (W0505 says so instead).
    watched: Vec<bool>,
    /// The rate `a` of every sine, cosine and tangent of `a·time + …` in the right-hand
    /// sides and residuals, and the shortest of their periods for these parameters.
    input_rates: Tape,
    input_period: Option<f64>,
    /// The derivatives forward sensitivities need, when compiled for them.
    sensitivity: Option<Box<Sensitivity>>,
    /// The model's symbol of each parameter slot, from `first_parameter` on.
    parameters: Vec<Sym>,
    first_parameter: usize,
    first_mode: usize,
}

/// The expressions of a model, over the model's symbols.
pub struct Source<'a> {
    pub rhs: &'a [Expr],
    /// The algebraic variables and their residuals (empty for an ODE).
    pub algebraic: &'a [Sym],
    /// Their names, for labels.
    pub algebraic_names: &'a [String],
    pub residuals: &'a [Expr],
    pub outputs: &'a [Expr],
    pub stops: &'a [Expr],
    /// `assert` conditions and their margins, one for one; the first `asserts` are the
    /// model's, which `stop_on_limit` stops at, the rest bgl's own checks.
    pub limits: &'a [Expr],
    pub margins: &'a [Expr],
    pub asserts: usize,
    /// The value of every constant symbol (NaN for the others), parameters included:
    /// parameters are inputs of the program, set again with [`Program::set_parameters`].
    pub values: &'a [f64],
    /// The parameters, and their names for labels.
    pub parameters: &'a [Sym],
    pub parameter_names: &'a [String],
    /// The symbols of `y`, in order, and their names.
    pub states: &'a [Sym],
    pub state_names: &'a [String],
    pub time: Sym,
    /// Also compile the derivatives that forward sensitivities need (see [`Program::derivatives`]).
    pub sensitivity: bool,
}

/// The derivatives of a model that its forward sensitivities need besides `∂f/∂y` and
/// `∂g/∂y`: of the right-hand sides and residuals by the parameters, of the outputs by the states and the parameters,
/// of the event functions by the states, time and the parameters. Parameter columns are
/// numbered from 0 (the program's parameter slots, in [`Program::parameters`]' order).
#[derive(Clone, Debug)]
struct Sensitivity {
    rhs_p: Entries,
    residuals_p: Entries,
    outputs_y: Entries,
    outputs_p: Entries,
    gaps_y: Entries,
    gaps_p: Entries,
    gaps_t: Entries,
}

/// Which derivatives of a program (see [`Program::derivatives`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Derivative {
    /// `∂f/∂p`: (state, parameter).
    RhsByParameters,
    /// `∂g/∂p` of the algebraic residuals: (residual, parameter).
    ResidualsByParameters,
    /// `∂h/∂y`: (output, state).
    OutputsByStates,
    /// `∂h/∂p`: (output, parameter).
    OutputsByParameters,
    /// `∂g/∂y` of the event functions: (relation, state).
    GapsByStates,
    /// `∂g/∂p`: (relation, parameter).
    GapsByParameters,
    /// `∂g/∂t`: (relation, 0).
    GapsByTime,
}

/// Non-zero partial derivatives of `rows` in slots `0..width`, compiled by `tape`.
fn jacobian_of(rows: &[Expr], width: usize, tape: &dyn Fn(&[Expr]) -> Tape) -> Entries {
    derivatives_of(rows, 0..width, tape)
}

/// Non-zero partial derivatives of `rows` by the slots in `columns`, compiled by `tape`;
/// their positions are (row, slot).
fn derivatives_of(
    rows: &[Expr],
    columns: std::ops::Range<usize>,
    tape: &dyn Fn(&[Expr]) -> Tape,
) -> Entries {
    let mut positions = Vec::new();
    let mut values = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        // Only the variables the row uses: the pattern comes from the expressions.
        for s in r
            .symbols()
            .into_iter()
            .filter(|s| columns.contains(&(s.0 as usize)))
        {
            let d = diff(r, s);
            if !d.is_zero() {
                positions.push((i, s.0 as usize));
                values.push(d);
            }
        }
    }
    Entries {
        positions,
        values: tape(&values),
    }
}

/// Each parameter's value (NaN for one `values` lacks) into `slots`, in order.
fn parameter_values(parameters: &[Sym], values: &[f64], slots: &mut [f64]) {
    for (slot, s) in slots.iter_mut().zip(parameters) {
        *slot = values.get(s.0 as usize).copied().unwrap_or(f64::NAN);
    }
}

impl Program {
    pub fn new(src: &Source) -> Program {
        let n = src.states.len();
        let m = src.algebraic.len();
        let width = n + m;
        // States first, then algebraic variables: their slots in `y`.
        let slots: HashMap<Sym, usize> = src
            .states
            .iter()
            .chain(src.algebraic)
            .enumerate()
            .map(|(i, s)| (*s, i))
            .collect();
        // Slots: [y | time | parameters | modes].
        let first_parameter = width + 1;
        let first_mode = first_parameter + src.parameters.len();
        let parameter_slot: HashMap<Sym, usize> = src
            .parameters
            .iter()
            .enumerate()
            .map(|(j, s)| (*s, first_parameter + j))
            .collect();
        let slot_of = |s: Sym| -> Option<Expr> {
            if s == src.time {
                return Some(Expr::Sym(Sym(width as u32)));
            }
            if let Some(&i) = slots.get(&s).or_else(|| parameter_slot.get(&s)) {
                return Some(Expr::Sym(Sym(i as u32)));
            }
            src.values
                .get(s.0 as usize)
                .filter(|v| !v.is_nan())
                .map(|v| Expr::Num(*v))
        };
        let fold = |x: &Expr| simplify_substituted(x, &slot_of);
        let name = |s: Sym| match s.0 as usize {
            i if i < n => src.state_names[i].clone(),
            i if i < width => src.algebraic_names[i - n].clone(),
            i if i == width => "time".to_string(),
            i if i < first_mode => src.parameter_names[i - first_parameter].clone(),
            i => format!("mode{}", i - first_mode),
        };
        let printer = Printer::new(&name);
        let mut freezer = Freezer::new(first_mode);
        let mut freeze = |x: &Expr| freezer.freeze(&fold(x));
        let rhs: Vec<Expr> = src.rhs.iter().map(&mut freeze).collect();
        let residuals: Vec<Expr> = src.residuals.iter().map(&mut freeze).collect();
        let outputs: Vec<Expr> = src.outputs.iter().map(&mut freeze).collect();
        let stops: Vec<Expr> = src.stops.iter().map(&mut freeze).collect();
        let limits: Vec<Expr> = src
            .limits
            .iter()
            .chain(src.margins)
            .map(&mut freeze)
            .collect();
        let relations = freezer.relations;
        let inputs = first_mode + relations.len();
        let mut slots = vec![0.0; inputs];
        let parameter_slots = &mut slots[first_parameter..first_mode];
        parameter_values(src.parameters, src.values, parameter_slots);
        let fixed = first_parameter..first_mode;
        let tape = |exprs: &[Expr]| Tape::with_parameters(exprs, inputs, fixed.clone(), &slots);
        let jacobian = jacobian_of(&rhs, width, &tape);
        let residual_jacobian = jacobian_of(&residuals, width, &tape);
        let gaps: Vec<Expr> = relations.iter().map(|r| r.gap.clone()).collect();
        let time = Sym(width as u32);
        let driven = rhs.iter().chain(&residuals).any(|e| e.depends_on(time));
        let (slope_relations, slope_exprs, along) = slopes(&gaps, &rhs, n, width, driven);
        let live: Vec<Expr> = relations.iter().map(|r| r.live.clone()).collect();
        // Slots from time's to the first mode's hold the parameters.
        let parameter = |s: &Sym| s.0 > width as u32 && (s.0 as usize) < first_mode;
        let (corner_tables, corner_exprs) =
            time_tables(rhs.iter().chain(&residuals), Sym(width as u32), &parameter);
        let (rate_relations, rate_exprs) =
            switching_rates(&relations, Sym(width as u32), first_mode);
        let inputs_in_time = rhs.iter().chain(&residuals).enumerate();
        let (_, input_rate_exprs) = sine_rates(inputs_in_time, Sym(width as u32), &parameter);
        let (time_relations, crossing_exprs) =
            time_relations(&relations, Sym(width as u32), first_mode);
        let sensitivity = src.sensitivity.then(|| {
            let p = first_parameter..first_mode;
            Box::new(Sensitivity {
                rhs_p: derivatives_of(&rhs, p.clone(), &tape),
                residuals_p: derivatives_of(&residuals, p.clone(), &tape),
                outputs_y: derivatives_of(&outputs, 0..width, &tape),
                outputs_p: derivatives_of(&outputs, p.clone(), &tape),
                gaps_y: derivatives_of(&gaps, 0..width, &tape),
                gaps_p: derivatives_of(&gaps, p, &tape),
                gaps_t: derivatives_of(&gaps, width..width + 1, &tape),
            })
        });
        let mut program = Program {
            n,
            m,
            rhs: tape(&rhs),
            residuals: tape(&residuals),
            jacobian,
            residual_jacobian,
            outputs: tape(&outputs),
            stops: tape(&stops),
            limits: tape(&limits),
            asserts: src.asserts,
            relations: relations
                .into_iter()
                .map(|r| Relation {
                    op: r.op,
                    label: printer.print(&r.live),
                })
                .collect(),
            gaps: tape(&gaps),
            live: tape(&live),
            slots: slots.clone(),
            breakpoints: Vec::new(),
            corner_tables,
            corners: tape(&corner_exprs),
            rate_relations,
            rates: tape(&rate_exprs),
            input_rates: tape(&input_rate_exprs),
            input_period: None,
            time_relations,
            crossings: tape(&crossing_exprs),
            fastest: None,
            slope_relations,
            along,
            watched: vec![true; slope_exprs.len()],
            slopes: tape(&slope_exprs),
            sensitivity,
            parameters: src.parameters.to_vec(),
            first_parameter,
            first_mode,
        };
        program.timing_of_parameters();
        program
    }

    /// Gives the parameters new values (`values` by symbol, as
    /// [`crate::model::Model::constant_values`] makes them): only what depends on them
    /// alone is computed again, nothing is compiled, and nothing at all when they are
    /// the values the program has.
    pub fn set_parameters(&mut self, values: &[f64]) {
        let mut given = vec![0.0; self.parameters.len()];
        parameter_values(&self.parameters, values, &mut given);
        let now = &mut self.slots[self.first_parameter..self.first_mode];
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        if same(now, &given) {
            return;
        }
        now.copy_from_slice(&given);
        let slots = &self.slots;
        if let Some(d) = &mut self.sensitivity {
            for e in [
                &mut d.rhs_p,
                &mut d.residuals_p,
                &mut d.outputs_y,
                &mut d.outputs_p,
                &mut d.gaps_y,
                &mut d.gaps_p,
                &mut d.gaps_t,
            ] {
                e.values.set_parameters(slots);
            }
        }
        for tape in [
            &mut self.rhs,
            &mut self.residuals,
            &mut self.jacobian.values,
            &mut self.residual_jacobian.values,
            &mut self.outputs,
            &mut self.stops,
            &mut self.limits,
            &mut self.gaps,
            &mut self.live,
            &mut self.corners,
            &mut self.rates,
            &mut self.input_rates,
            &mut self.crossings,
            &mut self.slopes,
        ] {
            tape.set_parameters(slots);
        }
        self.timing_of_parameters();
    }

    /// What the parameters decide of the run's timing: the inputs' shortest period, the
    /// fastest switching and the tables' corners in time.
    fn timing_of_parameters(&mut self) {
        let slots = &self.slots;
        self.input_rates.run(slots);
        self.input_period = (0..self.input_rates.len())
            .map(|i| std::f64::consts::TAU / self.input_rates.result(i).abs())
            .filter(|p| p.is_finite() && *p > 0.0)
            .min_by(f64::total_cmp);
        // The fastest switching, for these parameters: half a period of `sin(a·time)`.
        self.rates.run(slots);
        self.fastest = self
            .rate_relations
            .iter()
            .enumerate()
            .map(|(i, &k)| (k, std::f64::consts::PI / self.rates.result(i).abs()))
            .filter(|(_, h)| h.is_finite() && *h > 0.0)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        // The tables' corners in time, for these parameters.
        self.corners.run(slots);
        let mut times = Vec::new();
        for (k, xs) in self.corner_tables.iter().enumerate() {
            let (a, c) = (self.corners.result(2 * k), self.corners.result(2 * k + 1));
            if a != 0.0 && a.is_finite() && c.is_finite() {
                times.extend(xs.iter().map(|&p| (p - c) / a));
            }
        }
        times.retain(|t| t.is_finite());
        times.sort_by(f64::total_cmp);
        times.dedup();
        self.breakpoints = times;
    }

    /// The relation that can switch fastest (its condition holds a sine, cosine or
    /// tangent of `a·time + …`), and the time between two of its switches, π/|a|.
    pub fn fastest_switching(&self) -> Option<(usize, f64)> {
        self.fastest
    }

    /// The shortest period of the sines, cosines and tangents of time that drive the
    /// equations, for these parameters.
    pub fn shortest_input_period(&self) -> Option<f64> {
        self.input_period
    }

    /// Where inputs read from tables in time have their corners, in increasing order.
    pub fn breakpoints(&self) -> &[f64] {
        &self.breakpoints
    }

    pub fn output_count(&self) -> usize {
        self.outputs.len()
    }

    pub fn event_count(&self) -> usize {
        self.relations.len()
    }

    /// What relation `k` says, in state names.
    pub fn relation(&self, k: usize) -> &str {
        &self.relations[k].label
    }

    /// Differential plus algebraic variables: the length of `y`.
    pub fn width(&self) -> usize {
        self.n + self.m
    }

    pub fn mode(&self, k: usize) -> bool {
        self.slots[self.first_mode + k] != 0.0
    }

    fn load(&mut self, t: f64, y: &[f64]) {
        let w = self.width();
        self.slots[..w].copy_from_slice(&y[..w]);
        self.slots[w] = t;
    }

    /// Sets relation `k`'s mode (a sensitivity's jump at an event looks at both sides).
    pub fn set_mode(&mut self, k: usize, value: bool) {
        self.slots[self.first_mode + k] = if value { 1.0 } else { 0.0 };
    }

    /// Writes `g(t, y)` into `out` (length m); returns the first that is not finite.
    pub fn residuals(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        self.load(t, y);
        self.residuals.run_into(&self.slots, out)
    }

    /// Calls `set(row, column, value)` for every non-zero entry of `∂g/∂y`.
    pub fn residual_jacobian(&mut self, t: f64, y: &[f64], set: impl FnMut(usize, usize, f64)) {
        self.load(t, y);
        self.residual_jacobian
            .run(&mut self.residuals, &mut self.slots, set);
    }

    /// Writes `f(t, y)` into `out` (length n); returns the first component that is not finite.
    pub fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        // The slots are not loaded: every other evaluation loads them itself.
        let w = self.width();
        self.rhs.run_state_into(&y[..w], t, &self.slots, out)
    }

    /// Calls `set(row, column, value)` for every non-zero entry of `∂f/∂y`.
    pub fn jacobian(&mut self, t: f64, y: &[f64], set: impl FnMut(usize, usize, f64)) {
        self.load(t, y);
        self.jacobian.run(&mut self.rhs, &mut self.slots, set);
    }

    /// The model's symbol of each parameter slot: the columns of the derivatives by the
    /// parameters.
    pub fn parameters(&self) -> &[Sym] {
        &self.parameters
    }

    /// Whether the program was compiled with the derivatives of [`Program::derivatives`].
    pub fn has_sensitivity(&self) -> bool {
        self.sensitivity.is_some()
    }

    /// Calls `set(row, column, value)` for every non-zero entry of the derivatives asked
    /// for, at `t`, `y` and the current modes (nothing when the program was compiled
    /// without them).
    pub fn derivatives(
        &mut self,
        which: Derivative,
        t: f64,
        y: &[f64],
        mut set: impl FnMut(usize, usize, f64),
    ) {
        self.load(t, y);
        let Some(d) = self.sensitivity.as_deref_mut() else {
            return;
        };
        let (entries, offset) = match which {
            Derivative::RhsByParameters => (&mut d.rhs_p, self.first_parameter),
            Derivative::ResidualsByParameters => (&mut d.residuals_p, self.first_parameter),
            Derivative::OutputsByStates => (&mut d.outputs_y, 0),
            Derivative::OutputsByParameters => (&mut d.outputs_p, self.first_parameter),
            Derivative::GapsByStates => (&mut d.gaps_y, 0),
            Derivative::GapsByParameters => (&mut d.gaps_p, self.first_parameter),
            Derivative::GapsByTime => (&mut d.gaps_t, self.n + self.m),
        };
        // No difference quotients where a value is not finite: the sensitivity itself is
        // not, and the run says so.
        entries.values.run(&self.slots);
        for (k, &(i, j)) in entries.positions.iter().enumerate() {
            set(i, j - offset, entries.values.result(k));
        }
    }

    /// Where `∂f/∂y` (row, column) may be non-zero.
    pub fn jacobian_pattern(&self) -> &[(usize, usize)] {
        &self.jacobian.positions
    }

    /// Where `∂g/∂y` (residual, column) may be non-zero.
    pub fn residual_jacobian_pattern(&self) -> &[(usize, usize)] {
        &self.residual_jacobian.positions
    }

    /// The event functions: each relation's `a - b`.
    pub fn gaps(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.load(t, y);
        self.gaps.run_into(&self.slots, out);
    }

    /// The relations whose gaps' peaks the solver watches, in the order of
    /// [`Program::slopes`].
    pub fn slope_relations(&self) -> &[usize] {
        &self.slope_relations
    }

    /// The rate in time of each gap of [`Program::slope_relations`] along the trajectory
    /// (1 where it is not watched).
    pub fn slopes(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        if self.watched.iter().any(|w| *w) {
            self.load(t, y);
            self.slopes.run_into(&self.slots, out);
        }
        for (v, w) in out.iter_mut().zip(&self.watched) {
            if !*w || *v == 0.0 {
                *v = if *w { RESTING_SLOPE } else { 1.0 };
            }
        }
    }

    /// The watched slopes (their places among [`Program::slopes`]) of gaps that read
    /// algebraic variables, with their relations: the tape gives them no rate, the DAE
    /// solver does (from the algebraic variables settled along the trajectory).
    pub fn slopes_along(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.along
            .iter()
            .filter(|&&j| self.watched[j])
            .map(|&j| (j, self.slope_relations[j]))
    }

    /// Watches the peaks of the gaps over a run of `span`, but not of those that would
    /// switch more than [`MOST_WATCHED_SWITCHES`] times (for these parameters).
    pub fn watch_peaks(&mut self, span: f64) {
        for (j, &k) in self.slope_relations.iter().enumerate() {
            let every = self
                .rate_relations
                .iter()
                .enumerate()
                .filter(|(_, &r)| r == k)
                .map(|(i, _)| std::f64::consts::PI / self.rates.result(i).abs())
                .fold(f64::INFINITY, f64::min);
            // NaN (no span, no rate) watches.
            self.watched[j] = (span / every).partial_cmp(&MOST_WATCHED_SWITCHES)
                != Some(std::cmp::Ordering::Greater);
        }
    }

    /// Relation `k`'s gap at `(t, y)`.
    pub fn gap(&mut self, k: usize, t: f64, y: &[f64]) -> f64 {
        self.load(t, y);
        self.gaps.run(&self.slots);
        self.gaps.result(k)
    }

    /// Whether relation `k` holds at `(t, y)` against its mode: it changed since the
    /// mode was set (false on its edge).
    pub fn disagrees(&mut self, k: usize, t: f64, y: &[f64]) -> bool {
        if self.gap(k, t, y) == 0.0 {
            return false;
        }
        self.live.run(&self.slots);
        (self.live.result(k) != 0.0) != self.mode(k)
    }

    pub fn outputs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.load(t, y);
        self.outputs.run_into(&self.slots, out);
    }

    pub fn stopped(&mut self, t: f64, y: &[f64]) -> bool {
        if self.stops.is_empty() {
            return false;
        }
        self.load(t, y);
        self.stops.run(&self.slots);
        (0..self.stops.len()).any(|k| self.stops.result(k) != 0.0)
    }

    pub fn limit_count(&self) -> usize {
        self.limits.len() / 2
    }

    /// How many of the limits, first, are the model's (a failed one may stop the run).
    pub fn assert_count(&self) -> usize {
        self.asserts
    }

    /// Each limit's condition (1 where it holds, 0 where it fails), then each one's
    /// margin: `out` has twice [`Program::limit_count`] places.
    pub fn limits(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.load(t, y);
        self.limits.run_into(&self.slots, out);
    }

    /// Relation `k` crossed zero in `direction` (±1): its new mode.
    pub fn cross(&mut self, k: usize, direction: f64) -> bool {
        let value = self.relations[k].op.after_crossing(direction);
        self.set_mode(k, value);
        value
    }

    /// Sets every mode from the state. Where a relation sits exactly on its edge (a cable
    /// that starts slack at zero stretch) it looks a little ahead along the derivative.
    pub fn init_modes(&mut self, t: f64, y: &[f64], horizon: f64) {
        for _ in 0..2 {
            let mut derivative = vec![0.0; self.width()];
            self.rhs(t, y, &mut derivative[..self.n]);
            let ahead: Vec<f64> = y
                .iter()
                .zip(&derivative)
                .map(|(y, d)| y + horizon * d)
                .collect();
            self.load(t, y);
            self.gaps.run(&self.slots);
            self.live.run(&self.slots);
            let now: Vec<(bool, bool)> = (0..self.relations.len())
                .map(|k| (self.gaps.result(k) == 0.0, self.live.result(k) != 0.0))
                .collect();
            self.load(t + horizon, &ahead);
            self.live.run(&self.slots);
            for (k, (on_edge, value)) in now.into_iter().enumerate() {
                let value = if on_edge {
                    self.live.result(k) != 0.0
                } else {
                    value
                };
                self.set_mode(k, value);
            }
        }
    }

    /// Brings modes that disagree with the state (away from their edge) back in line;
    /// returns those that changed, with their new value.
    pub fn resync_modes(&mut self, t: f64, y: &[f64]) -> Vec<(usize, bool)> {
        if self.relations.is_empty() {
            return Vec::new();
        }
        self.load(t, y);
        self.gaps.run(&self.slots);
        self.live.run(&self.slots);
        let mut changed = Vec::new();
        for k in 0..self.relations.len() {
            if self.gaps.result(k) == 0.0 {
                continue;
            }
            let value = self.live.result(k) != 0.0;
            if value != self.mode(k) {
                self.set_mode(k, value);
                changed.push((k, value));
            }
        }
        changed
    }

    /// Whether some relation sits exactly on its edge.
    pub fn on_edge(&mut self, t: f64, y: &[f64]) -> bool {
        self.load(t, y);
        self.gaps.run(&self.slots);
        (0..self.gaps.len()).any(|k| self.gaps.result(k) == 0.0)
    }
}

impl Entries {
    /// Hands each entry of the derivatives of `rows` at `inputs` to `set(row, column,
    /// value)`. An entry whose analytic value is not finite gets a one-sided difference
    /// quotient of `rows` instead (forward, else backward, else zero): a law such as
    /// `sqrt(e)` has an infinite slope at `e = 0`, where the solver must still start, and
    /// a Newton iteration needs only an approximate matrix.
    fn run(&mut self, rows: &mut Tape, inputs: &mut [f64], mut set: impl FnMut(usize, usize, f64)) {
        self.values.run(inputs);
        let values = &self.values;
        let mut bad: Vec<usize> = (0..self.positions.len())
            .filter(|&k| !values.result(k).is_finite())
            .map(|k| self.positions[k].1)
            .collect();
        if bad.is_empty() {
            for (k, &(i, j)) in self.positions.iter().enumerate() {
                set(i, j, self.values.result(k));
            }
            return;
        }
        bad.sort_unstable();
        bad.dedup();
        rows.run(inputs);
        let base: Vec<f64> = (0..rows.len()).map(|i| rows.result(i)).collect();
        let mut columns: HashMap<usize, Vec<f64>> = HashMap::default();
        for &j in &bad {
            let at = inputs[j];
            let h = f64::EPSILON.sqrt() * at.abs().max(1.0);
            let mut column = vec![f64::NAN; base.len()];
            for step in [h, -h] {
                inputs[j] = at + step;
                rows.run(inputs);
                for (i, c) in column.iter_mut().enumerate().filter(|(_, c)| c.is_nan()) {
                    let q = (rows.result(i) - base[i]) / step;
                    if q.is_finite() {
                        *c = q;
                    }
                }
            }
            inputs[j] = at;
            column
                .iter_mut()
                .filter(|c| c.is_nan())
                .for_each(|c| *c = 0.0);
            columns.insert(j, column);
        }
        for (k, &(i, j)) in self.positions.iter().enumerate() {
            let v = self.values.result(k);
            let v = if v.is_finite() { v } else { columns[&j][i] };
            set(i, j, v);
        }
    }
}

/// The most switches of one relation whose every crossing the solver goes back for.
pub const MOST_WATCHED_SWITCHES: f64 = 1e5;

/// What a watched slope that is exactly zero (a variable at rest) is given instead: a zero
/// over a stretch would be a root found at and near the same time, which the solvers
/// refuse. Not `f64::MIN_POSITIVE`: the root search divides the value by the difference of
/// two gaps, and with subnormals flushed to zero (as `solve` runs) that quotient vanished,
/// the search lost its bracket and divided by zero.
pub const RESTING_SLOPE: f64 = 1e-150;

/// Steps a period of an input sine may hold at most, unless a largest step is given: a
/// solver whose variables are at rest at both ends of a long step (a diode that conducts
/// only on the sine's crest) sees nothing of what happened in between and would step
/// over whole half-waves.
pub const STEPS_PER_INPUT_PERIOD: f64 = 8.0;

/// For each gap that varies in time of itself and reads no algebraic variable (slots
/// `n..width`), its relation and its rate along the trajectory ([`gap_rate`]); and each
/// gap that reads an algebraic variable where the gap or the model (`driven`) reads time,
/// with 1 in place of its rate and its place among the slopes in the third list.
fn slopes(
    gaps: &[Expr],
    rhs: &[Expr],
    n: usize,
    width: usize,
    driven: bool,
) -> (Vec<usize>, Vec<Expr>, Vec<usize>) {
    let time = Sym(width as u32);
    let (mut relations, mut rates, mut along) = (Vec::new(), Vec::new(), Vec::new());
    for (k, gap) in gaps.iter().enumerate() {
        let used = gap.symbols();
        let algebraic = used.iter().any(|s| (n..width).contains(&(s.0 as usize)));
        if algebraic && (driven || used.contains(&time)) {
            along.push(relations.len());
            relations.push(k);
            rates.push(Expr::Num(1.0));
        } else if !algebraic && used.contains(&time) {
            relations.push(k);
            rates.push(gap_rate(gap, time, &|s| rhs.get(s.0 as usize)));
        }
    }
    (relations, rates, along)
}

/// A gap's rate in time along the trajectory, `∂g/∂t + Σ ∂g/∂xᵢ·ẋᵢ`, where `rate`
/// gives each state's derivative (and nothing for the symbols that do not vary): where
/// it is zero the gap peaks.
pub fn gap_rate<'e>(gap: &Expr, time: Sym, rate: &dyn Fn(Sym) -> Option<&'e Expr>) -> Expr {
    let mut terms = vec![diff(gap, time)];
    for s in gap.symbols() {
        if let Some(dx) = rate(s).filter(|_| s != time) {
            terms.push(diff(gap, s) * dx.clone());
        }
    }
    simplify(&Expr::add(terms))
}

/// Every table read at an affine function of time (`interp(road, time)`,
/// `interp(t, 2*time - a)`), with the `a` and `c` of its argument `a·time + c` (in the
/// parameters): where it passes its points is known before the run.
pub fn time_tables<'a>(
    exprs: impl Iterator<Item = &'a Expr>,
    time: Sym,
    parameter: &dyn Fn(&Sym) -> bool,
) -> (Vec<Vec<f64>>, Vec<Expr>) {
    let mut tables = Vec::new();
    let mut coefficients = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for e in exprs {
        e.for_each_node(&mut |node| {
            let Expr::Table(table, x) = node else {
                return;
            };
            // Depending on time, and on nothing that varies but time.
            if !x.depends_on(time) || !seen.insert((table.key().0.to_string(), (**x).clone())) {
                return;
            }
            let Some((a, c)) = solve_linear(x, time) else {
                return;
            };
            if !a.symbols().iter().chain(c.symbols().iter()).all(parameter) {
                return;
            }
            tables.push(table.xs.clone());
            coefficients.push(a);
            coefficients.push(c);
        });
    }
    (tables, coefficients)
}

/// The relations whose gap is `a·time + c` with `a` and `c` in parameters alone: the
/// relations' indices, and for each `-c/a` (when it switches) and `a`.
fn time_relations(relations: &[Frozen], time: Sym, first_mode: usize) -> (Vec<usize>, Vec<Expr>) {
    let parameter = |s: &Sym| s.0 > time.0 && (s.0 as usize) < first_mode;
    let (mut which, mut exprs) = (Vec::new(), Vec::new());
    for (k, r) in relations.iter().enumerate() {
        if !r.gap.depends_on(time) {
            continue;
        }
        let Some((a, c)) = solve_linear(&r.gap, time) else {
            continue;
        };
        if a.symbols().iter().chain(c.symbols().iter()).all(parameter) {
            which.push(k);
            exprs.push(simplify(&(-(c.clone()) / a.clone())));
            exprs.push(a);
        }
    }
    (which, exprs)
}

/// The rate in time of every sine, cosine and tangent argument in each relation's gap,
/// where it depends on parameters alone: `(relation, a)` for `sin(a·time + c)`.
fn switching_rates(relations: &[Frozen], time: Sym, first_mode: usize) -> (Vec<usize>, Vec<Expr>) {
    let parameter = |s: &Sym| s.0 > time.0 && (s.0 as usize) < first_mode;
    sine_rates(
        relations.iter().map(|r| &r.gap).enumerate(),
        time,
        &parameter,
    )
}

/// The same for any expressions, each numbered: `(k, a)` for each `sin(a·time + c)` in
/// expression `k` whose `a` reads only symbols that are `parameter`s.
pub fn sine_rates<'a>(
    exprs: impl Iterator<Item = (usize, &'a Expr)>,
    time: Sym,
    parameter: &dyn Fn(&Sym) -> bool,
) -> (Vec<usize>, Vec<Expr>) {
    let (mut which, mut rates) = (Vec::new(), Vec::new());
    for (k, e) in exprs {
        e.for_each_node(&mut |node| {
            let Expr::Call(Func::Sin | Func::Cos | Func::Tan, args) = node else {
                return;
            };
            let Some((a, _)) = solve_linear(&args[0], time) else {
                return;
            };
            if !a.is_zero() && a.symbols().iter().all(parameter) {
                which.push(k);
                rates.push(a);
            }
        });
    }
    (which, rates)
}

/// A relation held as a mode: its kind, its gap `a - b` (the event function) and the
/// relation itself (its truth from the state).
#[derive(Clone, Debug)]
pub struct Frozen {
    pub op: CmpOp,
    pub gap: Expr,
    pub live: Expr,
}

/// Replaces every relation by a mode symbol `Sym(first_mode + k)`, collecting them: the
/// compiled program and the exports hold each relation's truth between events so.
pub struct Freezer {
    first_mode: usize,
    pub relations: Vec<Frozen>,
    /// Each relation's index, so that a relation met again takes the same slot.
    index: BTreeMap<Expr, usize>,
}

impl Freezer {
    pub fn new(first_mode: usize) -> Freezer {
        Freezer {
            first_mode,
            relations: Vec::new(),
            index: BTreeMap::new(),
        }
    }

    /// `e` with its relations (inner ones first) replaced by their mode symbols.
    pub fn freeze(&mut self, e: &Expr) -> Expr {
        // Without relations (most laws) it is its own frozen form, shared, not rebuilt.
        let mut relations = false;
        e.for_each_node(&mut |x| relations |= matches!(x, Expr::Cmp(..)));
        if relations {
            self.freeze_relations(e)
        } else {
            e.clone()
        }
    }

    fn freeze_relations(&mut self, e: &Expr) -> Expr {
        let inner = e.map_children(&mut |x| self.freeze_relations(x));
        let Expr::Cmp(op, a, b) = &inner else {
            return inner;
        };
        let k = match self.index.get(&inner) {
            Some(&k) => k,
            None => {
                self.relations.push(Frozen {
                    op: *op,
                    gap: simplify(&((**a).clone() - (**b).clone())),
                    live: inner.clone(),
                });
                self.index.insert(inner.clone(), self.relations.len() - 1);
                self.relations.len() - 1
            }
        };
        Expr::Sym(Sym((self.first_mode + k) as u32))
    }
}
