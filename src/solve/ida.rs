//! IDA (variable-order BDF, Newton, a direct linear solver, analytic Jacobian) for a
//! system with algebraic variables: `x' = f(t, x, z)`, `0 = g(t, x, z)`.

use super::driver::{Step, Stepper};
use super::integrator::{Api, Memory};
use super::newton::{settle, Unsettled};
use super::sundials::{
    guarded, root_status, slice, write_jacobian, Context, DirectSolver, Vector, Weights,
    ROOT_FAILED,
};
use super::system::{DaeSystem, HybridSystem};
use super::{Failure, Matrix, Settings, Stats};
use std::ffi::{c_int, c_void};
use sundials_sys as sun;

struct UserData<'a, S: DaeSystem> {
    system: &'a mut S,
    non_finite: Option<(f64, usize, Vec<f64>)>,
    /// The linear solver's matrix.
    matrix: Matrix,
    /// Error weights scaled by each variable's size, unless `--atol` was given.
    weights: Option<Weights>,
}

pub struct Ida<'a, S: DaeSystem> {
    /// First, so that it is freed before what it points to.
    mem: Memory,
    /// Boxed so that the pointer IDA keeps stays valid.
    data: Box<UserData<'a, S>>,
    y: Vector,
    yp: Vector,
    _id: Vector,
    _direct: DirectSolver,
    ctx: Context,
}

static API: Api = Api {
    flag_name: sun::IDAGetReturnFlagName,
    free: sun::IDAFree,
    ss_tolerances: sun::IDASStolerances,
    wf_tolerances: sun::IDAWFtolerances,
    set_linear_solver: sun::IDASetLinearSolver,
    set_user_data: sun::IDASetUserData,
    set_max_num_steps: sun::IDASetMaxNumSteps,
    set_max_step: sun::IDASetMaxStep,
    set_stop_time: sun::IDASetStopTime,
    set_no_inactive_root_warn: sun::IDASetNoInactiveRootWarn,
    current_time: sun::IDAGetCurrentTime,
    last_step: sun::IDAGetLastStep,
    local_errors: sun::IDAGetEstLocalErrors,
    err_weights: sun::IDAGetErrWeights,
    root_info: sun::IDAGetRootInfo,
    dky: sun::IDAGetDky,
    steps: sun::IDAGetNumSteps,
    rhs_evals: sun::IDAGetNumResEvals,
    jacobian_evals: sun::IDAGetNumJacEvals,
    cause,
};

fn cause(flag: c_int, max_steps: i64) -> String {
    match flag {
        sun::IDA_TOO_MUCH_WORK => format!("more than {max_steps} steps before the next output time: the model is very stiff there, or a variable grows without bound"),
        sun::IDA_TOO_MUCH_ACC => "the requested accuracy cannot be reached in floating point: loosen --rtol or --atol".to_string(),
        sun::IDA_ERR_FAIL => "the error test failed repeatedly at the smallest step: a variable blows up, or a law jumps or kinks here".to_string(),
        sun::IDA_CONV_FAIL | sun::IDA_LINESEARCH_FAIL | sun::IDA_NO_RECOVERY => {
            "the Newton iteration failed repeatedly: an algebraic loop has no solution near here, or two solutions merge".to_string()
        }
        sun::IDA_RES_FAIL | sun::IDA_REP_RES_ERR | sun::IDA_FIRST_RES_FAIL => {
            "a residual is not a finite number (a division by zero, or a function outside its domain)".to_string()
        }
        sun::IDA_RTFUNC_FAIL => ROOT_FAILED.to_string(),
        _ => "the solver stopped".to_string(),
    }
}

extern "C" fn residual_callback<S: DaeSystem>(
    t: f64,
    y: sun::N_Vector,
    yp: sun::N_Vector,
    r: sun::N_Vector,
    data: *mut c_void,
) -> c_int {
    guarded(|| {
        // SAFETY: `data` is the boxed `UserData` that `Ida` registered and keeps alive;
        // IDA passes valid vectors of the problem's length.
        let (data, y, yp, r) = unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let w = data.system.width();
            (data, &*slice(y, w), &*slice(yp, w), slice(r, w))
        };
        let n = data.system.n();
        let bad = data.system.rhs(t, y, &mut r[..n]);
        for (ri, ypi) in r[..n].iter_mut().zip(yp) {
            *ri = ypi - *ri;
        }
        let bad = bad.or(data.system.residuals(t, y, &mut r[n..]).map(|k| n + k));
        match bad {
            None => 0,
            Some(i) => {
                if data.non_finite.is_none() {
                    data.non_finite = Some((t, i, y.to_vec()));
                }
                1
            }
        }
    })
}

extern "C" fn weights_callback<S: DaeSystem>(
    y: sun::N_Vector,
    ewt: sun::N_Vector,
    data: *mut c_void,
) -> c_int {
    guarded(|| {
        // SAFETY: `data` is the boxed `UserData` that `Ida` registered and keeps alive; IDA
        // passes vectors of the problem's length.
        let (data, y, ewt) = unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let w = data.system.width();
            (data, &*slice(y, w), slice(ewt, w))
        };
        match &mut data.weights {
            Some(weights) => {
                weights.fill(y, ewt);
                0
            }
            None => -1,
        }
    })
}

/// The rate of every variable at a settled point `(t, y)`: the states' from the
/// right-hand side, the algebraic variables' from where they settle a moment later along
/// it (zero if they do not). IDA starts from them, and the gaps' slopes read them.
fn rates<S: DaeSystem + ?Sized>(system: &mut S, t: f64, y: &[f64]) -> Vec<f64> {
    let n = system.n();
    let mut yp = vec![0.0; y.len()];
    system.rhs(t, y, &mut yp[..n]);
    if y.len() > n {
        let h = 1e-8 * t.abs().max(1.0);
        let mut ahead: Vec<f64> = y.iter().zip(&yp).map(|(v, d)| v + h * d).collect();
        if settle(system, t + h, &mut ahead).is_ok() {
            for i in n..y.len() {
                yp[i] = (ahead[i] - y[i]) / h;
            }
        }
    }
    yp
}

extern "C" fn root_callback<S: DaeSystem>(
    t: f64,
    y: sun::N_Vector,
    yp: sun::N_Vector,
    gout: *mut f64,
    data: *mut c_void,
) -> c_int {
    guarded(|| {
        // SAFETY: as in `residual_callback`; `gout` has one slot per event function.
        unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let w = data.system.width();
            let out = std::slice::from_raw_parts_mut(gout, data.system.event_count());
            data.system
                .gaps_along(t, &*slice(y, w), &*slice(yp, w), out);
            root_status(t, out)
        }
    })
}

#[allow(clippy::too_many_arguments)]
extern "C" fn jacobian_callback<S: DaeSystem>(
    t: f64,
    cj: f64,
    y: sun::N_Vector,
    _yp: sun::N_Vector,
    _r: sun::N_Vector,
    jac: sun::SUNMatrix,
    data: *mut c_void,
    _tmp1: sun::N_Vector,
    _tmp2: sun::N_Vector,
    _tmp3: sun::N_Vector,
) -> c_int {
    guarded(|| {
        // SAFETY: as in `residual_callback`; `jac` is the width×width matrix of
        // `data.matrix`'s kind attached in `new`, made for this Jacobian's pattern.
        unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let (n, w) = (data.system.n(), data.system.width());
            let y = &*slice(y, w);
            let mut finite = true;
            let system = &mut *data.system;
            // dF/dy + cj dF/dy' for F = y' - f (rows 0..n) and F = g (rows n..).
            write_jacobian(jac, w, &data.matrix, |add| {
                for i in 0..n {
                    add(i, i, cj);
                }
                system.jacobian(t, y, &mut |i, j, v| {
                    finite &= v.is_finite();
                    add(i, j, -v);
                });
                system.residual_jacobian(t, y, &mut |k, j, v| {
                    finite &= v.is_finite();
                    add(n + k, j, v);
                });
            });
            if finite {
                0
            } else {
                1
            }
        }
    })
}

impl<'a, S: DaeSystem> Ida<'a, S> {
    /// Sets up IDA from the states in `y0`, with a direct linear solver over the matrix
    /// given; the algebraic variables are settled first.
    pub fn new(
        system: &'a mut S,
        y0: &[f64],
        settings: &Settings,
        matrix: Matrix,
    ) -> Result<Ida<'a, S>, Failure> {
        let (n, w) = (system.n(), system.width());
        let mut y_start = y0.to_vec();
        y_start.resize(w, 0.0);
        settle(system, settings.start, &mut y_start)
            .map_err(|u| unsettled(settings.start, u, &y_start))?;
        let yp_start = rates(system, settings.start, &y_start);
        let ctx = Context::new()?;
        let y = ctx.vector(&y_start)?;
        let yp = ctx.vector(&yp_start)?;
        let kinds: Vec<f64> = (0..w).map(|i| if i < n { 1.0 } else { 0.0 }).collect();
        let id = ctx.vector(&kinds)?;
        let direct = ctx.direct_solver(&y, &matrix)?;
        // SAFETY: a new IDA memory in a valid context, owned (and checked) by `Memory`.
        let mem = Memory::new(unsafe { sun::IDACreate(ctx.0) }, &API, settings)?;
        let mut s = Ida {
            mem,
            data: Box::new(UserData {
                system,
                non_finite: None,
                matrix,
                weights: Weights::new(settings, w),
            }),
            y,
            yp,
            _id: id,
            _direct: direct,
            ctx,
        };
        let events = s.data.system.event_count();
        let weights = s
            .data
            .weights
            .is_some()
            .then_some(weights_callback::<S> as _);
        let data: *mut UserData<S> = &mut *s.data;
        let mem = s.mem.raw();
        // SAFETY: set-up calls on the memory and objects `s` owns; the boxed user data
        // outlives the memory that points to it (`mem` is dropped first).
        unsafe {
            s.mem.check(
                "the initial state",
                sun::IDAInit(
                    mem,
                    Some(residual_callback::<S>),
                    settings.start,
                    s.y.0,
                    s.yp.0,
                ),
            )?;
            s.mem
                .configure(settings, &s._direct, data.cast(), weights, events)?;
            s.mem.check(
                "the differential and algebraic variables",
                sun::IDASetId(mem, s._id.0),
            )?;
            // The algebraic variables are functions of the states: their accuracy follows
            // from the states', and an error test on them only shrinks the steps.
            s.mem
                .check("the error test", sun::IDASetSuppressAlg(mem, 1))?;
            s.mem.check(
                "the Jacobian",
                sun::IDASetJacFn(mem, Some(jacobian_callback::<S>)),
            )?;
            if events > 0 {
                s.mem.check(
                    "the event functions",
                    sun::IDARootInit(mem, events as c_int, Some(root_callback::<S>)),
                )?;
            }
            // The start is consistent already; IDACalcIC confirms it to IDA's own tolerance.
            let first = settings
                .output_times()
                .get(1)
                .copied()
                .unwrap_or(settings.stop);
            let flag = sun::IDACalcIC(mem, sun::IDA_YA_YDP_INIT, first);
            if flag < 0 {
                return Err(s.failure(flag));
            }
            s.mem.check(
                "the consistent start",
                sun::IDAGetConsistentIC(mem, s.y.0, s.yp.0),
            )?;
        }
        Ok(s)
    }

    /// Explains a failed call: when, which variable and why, with the worst residual.
    fn failure(&mut self, flag: c_int) -> Failure {
        let (n, w) = (self.data.system.n(), self.data.system.width());
        let non_finite = self.data.non_finite.clone();
        let mut failure = self
            .mem
            .failure(&self.ctx, flag, w, n, non_finite, |_, _| None);
        let y = self.y.slice().to_vec();
        let mut g = vec![0.0; self.data.system.m()];
        self.data.system.residuals(failure.time, &y, &mut g);
        failure.residual = g
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map(|(k, v)| (k, *v));
        failure
    }
}

/// `y` is where Newton's method stopped: kept when a residual there is not a number, so
/// that the failure can say which part of its equation is not.
fn unsettled(time: f64, u: Unsettled, y: &[f64]) -> Failure {
    Failure {
        time,
        step: 0.0,
        flag: "no consistent start".to_string(),
        cause: if u.residual.is_finite() {
            "Newton's method found no values of the algebraic loop's unknowns that satisfy its equations"
        } else {
            "an algebraic loop's equation is not a number there (a division by zero, or a function outside its domain such as the square root of a negative value), so Newton's method cannot settle its unknowns"
        }
        .to_string(),
        state: None,
        residual: Some((u.variable, u.residual)),
        point: (!u.residual.is_finite()).then(|| y.into()),
    }
}

impl<S: HybridSystem> Stepper for Ida<'_, S> {
    fn system(&mut self) -> &mut dyn HybridSystem {
        self.data.system
    }

    fn y(&self) -> &[f64] {
        self.y.slice()
    }

    fn advance(&mut self, tout: f64, one_step: bool) -> Result<Step, Failure> {
        let mut t = tout;
        let task = if one_step {
            sun::IDA_ONE_STEP
        } else {
            sun::IDA_NORMAL
        };
        // SAFETY: a fully set-up IDA memory and vectors.
        let flag =
            unsafe { sun::IDASolve(self.mem.raw(), tout, &mut t, self.y.0, self.yp.0, task) };
        if flag < 0 {
            return Err(self.failure(flag));
        }
        // IDA interpolates to `tout`, which is accurate for the states but not for strongly
        // nonlinear algebraic variables: settle those again at the returned states. (The
        // returned vector is IDA's output only; its own history is untouched.)
        let mut y = self.y.slice().to_vec();
        if settle(self.data.system, t, &mut y).is_ok() {
            self.y.slice_mut().copy_from_slice(&y);
        }
        Ok(Step {
            time: t,
            root: flag == sun::IDA_ROOT_RETURN,
        })
    }

    fn roots(&mut self, found: &mut [i32]) {
        self.mem.roots(found)
    }

    fn step_start(&self) -> f64 {
        self.mem.step_start()
    }

    /// IDA's interpolant holds the states to its tolerance, not the algebraic variables
    /// (they are out of its error test): those are settled at the states.
    fn interpolate(&mut self, t: f64, y: &mut [f64]) -> bool {
        self.mem.interpolate(&self.ctx, t, y) && settle(self.data.system, t, y).is_ok()
    }

    fn restart(&mut self, t: f64) -> Result<(), Failure> {
        // The algebraic variables may jump at an event: settle them again, then restart
        // from a consistent point.

        let mut y = self.y.slice().to_vec();
        settle(self.data.system, t, &mut y).map_err(|u| unsettled(t, u, &y))?;
        let yp = rates(self.data.system, t, &y);
        self.y.slice_mut().copy_from_slice(&y);
        self.yp.slice_mut().copy_from_slice(&yp);
        // SAFETY: valid memory and vectors.
        self.mem.check("the restart after an event", unsafe {
            sun::IDAReInit(self.mem.raw(), t, self.y.0, self.yp.0)
        })
    }

    fn set_stop_time(&mut self, t: f64) -> Result<(), Failure> {
        self.mem.set_stop_time(t)
    }

    fn set_y(&mut self, y: &[f64]) {
        self.y.slice_mut().copy_from_slice(y);
    }

    fn stats(&self) -> Stats {
        self.mem.stats()
    }
}
