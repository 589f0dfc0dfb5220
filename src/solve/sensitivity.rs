//! Forward sensitivities: the states together with their derivatives by chosen
//! parameters, `s = ∂x/∂p`, which obey `s' = (∂f/∂x)·s + (∂f/∂z)·σ + (∂f/∂p)·d`, where
//! `d` says how every parameter slot moves with `p` (bound parameters follow their
//! bindings) and, for the algebraic variables `z` of a DAE, `σ = ∂z/∂p` solves the
//! linearised residuals `(∂g/∂z)·σ = −(∂g/∂x)·s − (∂g/∂p)·d` at each evaluation (so the
//! Newton iteration on `z` stays the model's own). CVODE (or IDA) integrates the states
//! and their sensitivities as one system, its error test covering the sensitivities too
//! (CVODES's simultaneous corrector), with a Newton matrix block diagonal in `∂f/∂x`. At
//! an event whose time moves with `p` the sensitivities jump by `(f⁻ − f⁺)·∂τ/∂p`, where
//! `∂τ/∂p = −(∂h/∂y·s + ∂h/∂p·d) / (dh/dt)` for the event function `h`.

use super::system::{DaeSystem, HybridSystem, OdeSystem};
use super::{cvode, driver, ida, matrix_for, sundials, Failure, Run, Settings, Solver};
use crate::compile::{Derivative, Program};
use nalgebra::{DMatrix, DVector};

/// A program's variables laid out as `[x, s(1) … s(k), z]`: the states, their
/// sensitivities to each parameter, then the algebraic variables, so that the states come
/// first as the integrators expect. Its outputs are the program's, then their
/// sensitivities, one block a parameter.
struct Sensitive<'a> {
    program: &'a mut Program,
    /// For each parameter, how each of the program's parameter slots moves with it.
    directions: Vec<Vec<f64>>,
    n: usize,
    m: usize,
    /// The program's own `y = [x, z]`, gathered for each call.
    base: Vec<f64>,
    /// Scratch for the entries of one derivative, and of another.
    by_states: Vec<(usize, usize, f64)>,
    by_parameters: Vec<(usize, usize, f64)>,
    /// Relations that changed their mode since the last restart, and their mode before.
    before: Vec<(usize, bool)>,
}

/// Which derivative by the variables [`Sensitive::collect`] takes.
#[derive(Clone, Copy)]
enum ByStates {
    Rhs,
    Of(Derivative),
}

impl Sensitive<'_> {
    fn blocks(&self) -> usize {
        1 + self.directions.len()
    }

    /// Where the program's variable `j` is in the augmented `y`.
    fn index(&self, j: usize) -> usize {
        if j < self.n {
            j
        } else {
            self.n * self.blocks() + (j - self.n)
        }
    }

    /// The program's `y` out of the augmented one, into `self.base`.
    fn gather(&mut self, y: &[f64]) {
        let (n, m, at) = (self.n, self.m, self.n * self.blocks());
        self.base.clear();
        self.base.extend_from_slice(&y[..n]);
        self.base.extend_from_slice(&y[at..at + m]);
    }

    /// Each parameter's sensitivities of all the program's variables, `[s, σ]`: the
    /// states' from `y`, the algebraic variables' solved from the linearised residuals at
    /// (t, base). `None` where `∂g/∂z` is singular.
    fn sensitivities(&mut self, t: f64, y: &[f64]) -> Option<Vec<Vec<f64>>> {
        let (n, m, k) = (self.n, self.m, self.directions.len());
        let mut all: Vec<Vec<f64>> = (0..k)
            .map(|b| {
                let mut s = y[n * (b + 1)..n * (b + 2)].to_vec();
                s.resize(n + m, 0.0);
                s
            })
            .collect();
        if m == 0 {
            return Some(all);
        }
        let mut gz = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DMatrix::<f64>::zeros(m, k);
        let Sensitive {
            program,
            base,
            directions,
            ..
        } = self;
        program.residual_jacobian(t, base, |i, j, v| {
            if j < n {
                for (b, s) in all.iter().enumerate() {
                    rhs[(i, b)] -= v * s[j];
                }
            } else {
                gz[(i, j - n)] = v;
            }
        });
        program.derivatives(Derivative::ResidualsByParameters, t, base, |i, j, v| {
            for (b, d) in directions.iter().enumerate() {
                rhs[(i, b)] -= v * d[j];
            }
        });
        let sigma = gz.lu().solve(&rhs)?;
        for (b, s) in all.iter_mut().enumerate() {
            for i in 0..m {
                s[n + i] = sigma[(i, b)];
            }
        }
        Some(all)
    }

    /// Fills the two scratch lists with the derivatives asked for at (t, base).
    fn collect(&mut self, states: ByStates, parameters: Derivative, t: f64) {
        let Sensitive {
            program,
            base,
            by_states,
            by_parameters,
            ..
        } = self;
        by_states.clear();
        let push = |i, j, v| by_states.push((i, j, v));
        match states {
            ByStates::Rhs => program.jacobian(t, base, push),
            ByStates::Of(which) => program.derivatives(which, t, base, push),
        }
        by_parameters.clear();
        program.derivatives(parameters, t, base, |i, j, v| by_parameters.push((i, j, v)));
    }

    /// `out[rows·b + i] = (A·s_b + B·d_b)[i]` for each parameter `b`, with the scratch
    /// lists' A (by the program's variables) and B.
    fn combine(&self, sensitivities: &[Vec<f64>], out: &mut [f64], rows: usize) {
        for (b, (s, d)) in sensitivities.iter().zip(&self.directions).enumerate() {
            let block = &mut out[rows * b..rows * (b + 1)];
            block.fill(0.0);
            for &(i, j, v) in &self.by_states {
                block[i] += v * s[j];
            }
            for &(i, j, v) in &self.by_parameters {
                block[i] += v * d[j];
            }
        }
    }

    /// `dz/dt` along the solution, from `g(t, x, z) = 0`: `∂g/∂z·z' = −(∂g/∂x·x' + ∂g/∂t)`,
    /// with `∂g/∂t` a central difference (the residuals are closed forms).
    fn algebraic_rates(&mut self, t: f64, xdot: &[f64]) -> Option<Vec<f64>> {
        let (n, m) = (self.n, self.m);
        let mut gz = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DVector::<f64>::zeros(m);
        let Sensitive { program, base, .. } = self;
        program.residual_jacobian(t, base, |i, j, v| {
            if j < n {
                rhs[i] -= v * xdot[j];
            } else {
                gz[(i, j - n)] = v;
            }
        });
        let h = f64::EPSILON.cbrt() * t.abs().max(1.0);
        let (mut up, mut down) = (vec![0.0; m], vec![0.0; m]);
        program.residuals(t + h, base, &mut up);
        program.residuals(t - h, base, &mut down);
        for i in 0..m {
            rhs[i] -= (up[i] - down[i]) / (2.0 * h);
        }
        gz.lu().solve(&rhs).map(|v| v.iter().copied().collect())
    }
}

impl OdeSystem for Sensitive<'_> {
    fn n(&self) -> usize {
        self.n * self.blocks()
    }

    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        let n = self.n;
        self.gather(y);
        let (fx, fs) = out.split_at_mut(n);
        let Sensitive { program, base, .. } = self;
        if let Some(i) = program.rhs(t, base, fx) {
            return Some(i);
        }
        let Some(sensitivities) = self.sensitivities(t, y) else {
            return Some(n);
        };
        self.collect(ByStates::Rhs, Derivative::RhsByParameters, t);
        self.combine(&sensitivities, fs, n);
        fs.iter().position(|v| !v.is_finite()).map(|i| n + i)
    }

    fn jacobian(&mut self, t: f64, y: &[f64], set: &mut dyn FnMut(usize, usize, f64)) {
        self.gather(y);
        let (n, blocks, at) = (self.n, self.blocks(), self.n * self.blocks());
        let Sensitive { program, base, .. } = self;
        // The sensitivities' rows: ∂f/∂x on the diagonal blocks (their coupling to the
        // states and the algebraic variables left to the Newton iteration).
        program.jacobian(t, base, |i, j, v| {
            if j < n {
                for b in 0..blocks {
                    set(n * b + i, n * b + j, v);
                }
            } else {
                set(i, at + j - n, v);
            }
        });
    }

    // The program's event functions as a system: its relations, then the slopes of
    // those whose peaks are watched, so that a sensitivity run sees what a plain one does.
    fn event_count(&self) -> usize {
        OdeSystem::event_count(&*self.program)
    }

    fn gaps(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.gather(y);
        OdeSystem::gaps(&mut *self.program, t, &self.base, out)
    }
}

impl DaeSystem for Sensitive<'_> {
    fn m(&self) -> usize {
        self.m
    }

    fn residuals(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        self.gather(y);
        self.program.residuals(t, &self.base, out)
    }

    fn residual_jacobian(&mut self, t: f64, y: &[f64], set: &mut dyn FnMut(usize, usize, f64)) {
        self.gather(y);
        let (n, at) = (self.n, self.n * self.blocks());
        let Sensitive { program, base, .. } = self;
        program.residual_jacobian(t, base, |i, j, v| {
            set(i, if j < n { j } else { at + j - n }, v)
        });
    }

    fn gaps_along(&mut self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.gather(yp);
        let rates = std::mem::take(&mut self.base);
        self.gather(y);
        DaeSystem::gaps_along(&mut *self.program, t, &self.base, &rates, out);
    }
}

impl HybridSystem for Sensitive<'_> {
    fn output_count(&self) -> usize {
        self.program.output_count() * self.blocks()
    }

    fn outputs(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        let o = self.program.output_count();
        self.gather(y);
        let (h, hs) = out.split_at_mut(o);
        self.program.outputs(t, &self.base, h);
        let Some(sensitivities) = self.sensitivities(t, y) else {
            hs.fill(f64::NAN);
            return;
        };
        self.collect(
            ByStates::Of(Derivative::OutputsByStates),
            Derivative::OutputsByParameters,
            t,
        );
        self.combine(&sensitivities, hs, o);
    }

    fn stopped(&mut self, t: f64, y: &[f64]) -> bool {
        self.gather(y);
        self.program.stopped(t, &self.base)
    }

    fn limit_count(&self) -> usize {
        self.program.limit_count()
    }

    fn assert_count(&self) -> usize {
        self.program.assert_count()
    }

    fn limits(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.gather(y);
        self.program.limits(t, &self.base, out)
    }

    fn relation_count(&self) -> usize {
        HybridSystem::relation_count(&*self.program)
    }

    fn peaked(&self, j: usize) -> usize {
        HybridSystem::peaked(&*self.program, j)
    }

    fn gap(&mut self, k: usize, t: f64, y: &[f64]) -> f64 {
        self.gather(y);
        HybridSystem::gap(&mut *self.program, k, t, &self.base)
    }

    fn disagrees(&mut self, k: usize, t: f64, y: &[f64]) -> bool {
        self.gather(y);
        HybridSystem::disagrees(&mut *self.program, k, t, &self.base)
    }

    fn watch_peaks(&mut self, span: f64) {
        HybridSystem::watch_peaks(&mut *self.program, span)
    }

    fn cross(&mut self, k: usize, direction: f64) -> bool {
        if !self.before.iter().any(|&(r, _)| r == k) {
            self.before.push((k, self.program.mode(k)));
        }
        self.program.cross(k, direction)
    }

    fn resync_modes(&mut self, t: f64, y: &[f64]) -> Vec<(usize, bool)> {
        self.gather(y);
        let changed = self.program.resync_modes(t, &self.base);
        for &(k, value) in &changed {
            if !self.before.iter().any(|&(r, _)| r == k) {
                self.before.push((k, !value));
            }
        }
        changed
    }

    fn on_edge(&mut self, t: f64, y: &[f64]) -> bool {
        self.gather(y);
        self.program.on_edge(t, &self.base)
    }

    fn breakpoints(&self) -> &[f64] {
        self.program.breakpoints()
    }

    fn relation(&self, k: usize) -> &str {
        self.program.relation(k)
    }

    fn after_modes_changed(&mut self, t: f64, y: &mut [f64]) -> bool {
        let Some(&(first, _)) = self.before.first() else {
            return false;
        };
        let n = self.n;
        self.gather(y);
        let mut after = vec![0.0; n];
        let Sensitive { program, base, .. } = self;
        program.rhs(t, base, &mut after);
        let now: Vec<(usize, bool)> = self
            .before
            .iter()
            .map(|&(k, _)| (k, self.program.mode(k)))
            .collect();
        for &(k, old) in &self.before {
            self.program.set_mode(k, old);
        }
        // Everything from before the switch: the right-hand side, the sensitivities, and
        // the event function of the relation that switched (the first, when several did
        // at once).
        let mut prior = vec![0.0; n];
        let Sensitive { program, base, .. } = self;
        program.rhs(t, base, &mut prior);
        let sensitivities = self.sensitivities(t, y);
        let z_rates = if self.m > 0 {
            self.algebraic_rates(t, &prior)
        } else {
            Some(Vec::new())
        };
        self.collect(
            ByStates::Of(Derivative::GapsByStates),
            Derivative::GapsByParameters,
            t,
        );
        let mut rate = 0.0;
        let Sensitive { program, base, .. } = self;
        program.derivatives(Derivative::GapsByTime, t, base, |i, _, v| {
            if i == first {
                rate += v;
            }
        });
        for &(k, new) in &now {
            self.program.set_mode(k, new);
        }
        self.before.clear();
        let (Some(sensitivities), Some(z_rates)) = (sensitivities, z_rates) else {
            return false;
        };
        rate += self
            .by_states
            .iter()
            .filter(|e| e.0 == first)
            .map(|&(_, j, v)| v * if j < n { prior[j] } else { z_rates[j - n] })
            .sum::<f64>();
        if rate == 0.0 || !rate.is_finite() {
            // A grazing touch: the event's time does not move to first order.
            return false;
        }
        for (b, (s, d)) in sensitivities.iter().zip(&self.directions).enumerate() {
            let moved: f64 = self
                .by_states
                .iter()
                .filter(|e| e.0 == first)
                .map(|&(_, j, v)| v * s[j])
                .chain(
                    self.by_parameters
                        .iter()
                        .filter(|e| e.0 == first)
                        .map(|&(_, j, v)| v * d[j]),
                )
                .sum();
            let delay = -moved / rate;
            for i in 0..n {
                y[n * (b + 1) + i] += (prior[i] - after[i]) * delay;
            }
        }
        true
    }
}

/// Integrates `program` (compiled with its sensitivity derivatives) from `y0`: the
/// states, then each parameter's state sensitivities `∂x/∂p` at the start, in solver
/// order (the algebraic variables are settled). `directions[k]` says how each parameter
/// slot moves with parameter `k`. `record(t, row)` gets the states and their
/// sensitivities, then the outputs and theirs (one block a parameter), as [`super::run`]
/// does; `false` ends the run.
pub fn run_sensitive(
    program: &mut Program,
    directions: Vec<Vec<f64>>,
    y0: &[f64],
    settings: &Settings,
    mut record: impl FnMut(f64, &[f64]) -> bool,
) -> Result<Run, Failure> {
    let (n, m) = (program.n, program.m);
    let settings = &*super::limit_step(settings, program);
    let mut system = Sensitive {
        program,
        directions,
        n,
        m,
        base: Vec::new(),
        by_states: Vec::new(),
        by_parameters: Vec::new(),
        before: Vec::new(),
    };
    let blocks = system.blocks();
    let mut y = y0.to_vec();
    y.resize(system.width(), 0.0);
    let _flush = sundials::FlushSubnormals::new();
    // The modes from the start (the algebraic variables are settled by IDA, from 0).
    system.gather(&y);
    let horizon = 1e-9 * (settings.stop - settings.start);
    let Sensitive { program, base, .. } = &mut system;
    program.init_modes(settings.start, base, horizon);
    if n + m == 0 {
        // The outputs and their sensitivities at each output time and event.
        return super::clock::run_on_clock(&mut system, settings, &mut record);
    }
    let mut entries = Vec::new();
    system.jacobian(settings.start, &y, &mut |i, j, _| entries.push((i, j)));
    if m > 0 || settings.solver == Solver::Ida {
        let at = n * blocks;
        entries.extend(
            system
                .program
                .residual_jacobian_pattern()
                .iter()
                .map(|&(i, j)| (at + i, system.index(j))),
        );
        let matrix = matrix_for(system.width(), &entries, settings.linear);
        let solver = format!("IDA with forward sensitivities, {matrix}");
        let mut stepper = ida::Ida::new(&mut system, &y, settings, matrix)?;
        let mut run = driver::drive(&mut stepper, settings, &mut record)?;
        run.solver = solver;
        return Ok(run);
    }
    let matrix = matrix_for(n * blocks, &entries, settings.linear);
    let solver = format!("CVODE with forward sensitivities, {matrix}");
    let mut cvode = cvode::Cvode::new(&mut system, &y, settings, matrix)?;
    let mut run = driver::drive(&mut cvode, settings, &mut record)?;
    run.solver = solver;
    Ok(run)
}
