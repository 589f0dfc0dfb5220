//! IDA (variable-order BDF, Newton, dense direct solver, analytic Jacobian) for a program
//! with algebraic variables: `x' = f(t, x, z)`, `0 = g(t, x, z)`.

use super::driver::{Step, Stepper};
use super::newton::settle;
use super::sundials::{
    self, flag_name, guarded, largest_weighted, setup_failure, slice, write_jacobian, Context,
    DirectSolver, Vector, Weights,
};
use super::{Failure, Matrix, Settings, Stats};
use crate::compile::Program;
use std::ffi::{c_int, c_void};
use sundials_sys as sun;

struct UserData<'a> {
    program: &'a mut Program,
    non_finite: Option<(f64, usize, Vec<f64>)>,
    /// The linear solver's matrix.
    matrix: Matrix,
    /// Error weights scaled by each variable's size, unless `--atol` was given.
    weights: Option<Weights>,
}

pub struct Ida<'a> {
    /// Boxed so that the pointer IDA keeps stays valid.
    data: Box<UserData<'a>>,
    y: Vector,
    yp: Vector,
    id: Vector,
    direct: Option<DirectSolver>,
    mem: *mut c_void,
    max_steps: i64,
    ctx: Context,
}

impl Drop for Ida<'_> {
    fn drop(&mut self) {
        if !self.mem.is_null() {
            // SAFETY: created by the solver's constructor in `new` and freed once, before
            // the linear solver, the vectors and the context it uses (dropped after this).
            unsafe { sun::IDAFree(&mut self.mem) };
        }
    }
}

fn name(flag: c_int) -> String {
    flag_name(flag, sun::IDAGetReturnFlagName)
}

fn check(what: &str, flag: c_int) -> Result<(), Failure> {
    sundials::check(what, flag, sun::IDAGetReturnFlagName)
}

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
        _ => "the solver stopped".to_string(),
    }
}

extern "C" fn residual_callback(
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
            let data = &mut *data.cast::<UserData>();
            let w = data.program.width();
            (data, &*slice(y, w), &*slice(yp, w), slice(r, w))
        };
        let n = data.program.n;
        let bad = data.program.rhs(t, y, &mut r[..n]);
        for (ri, ypi) in r[..n].iter_mut().zip(yp) {
            *ri = ypi - *ri;
        }
        let bad = bad.or(data.program.residuals(t, y, &mut r[n..]).map(|k| n + k));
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

extern "C" fn weights_callback(y: sun::N_Vector, ewt: sun::N_Vector, data: *mut c_void) -> c_int {
    guarded(|| {
        // SAFETY: `data` is the boxed `UserData` that `Ida` registered and keeps alive; IDA
        // passes vectors of the problem's length.
        let (data, y, ewt) = unsafe {
            let data = &mut *data.cast::<UserData>();
            let w = data.program.width();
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

extern "C" fn root_callback(
    t: f64,
    y: sun::N_Vector,
    _yp: sun::N_Vector,
    gout: *mut f64,
    data: *mut c_void,
) -> c_int {
    guarded(|| {
        // SAFETY: as in `residual_callback`; `gout` has one slot per event function.
        unsafe {
            let data = &mut *data.cast::<UserData>();
            let w = data.program.width();
            let out = std::slice::from_raw_parts_mut(gout, data.program.event_count());
            data.program.gaps(t, &*slice(y, w), out);
        }
        0
    })
}

#[allow(clippy::too_many_arguments)]
extern "C" fn jacobian_callback(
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
            let data = &mut *data.cast::<UserData>();
            let (n, w) = (data.program.n, data.program.width());
            let y = &*slice(y, w);
            let mut finite = true;
            let program = &mut data.program;
            // dF/dy + cj dF/dy' for F = y' - f (rows 0..n) and F = g (rows n..).
            write_jacobian(jac, w, &data.matrix, |add| {
                for i in 0..n {
                    add(i, i, cj);
                }
                program.jacobian(t, y, |i, j, v| {
                    finite &= v.is_finite();
                    add(i, j, -v);
                });
                program.residual_jacobian(t, y, |k, j, v| {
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

impl<'a> Ida<'a> {
    /// Sets up IDA from the states in `y0`, with a direct linear solver over the matrix
    /// given; the algebraic variables are settled first.
    pub fn new(
        program: &'a mut Program,
        y0: &[f64],
        settings: &Settings,
        matrix: Matrix,
    ) -> Result<Ida<'a>, Failure> {
        let (n, w) = (program.n, program.width());
        let mut y_start = y0.to_vec();
        y_start.resize(w, 0.0);
        settle(program, settings.start, &mut y_start).map_err(|u| unsettled(settings.start, u))?;
        let mut yp_start = vec![0.0; w];
        program.rhs(settings.start, &y_start, &mut yp_start[..n]);
        let ctx = Context::new()?;
        let y = ctx.vector(&y_start)?;
        let yp = ctx.vector(&yp_start)?;
        let kinds: Vec<f64> = (0..w).map(|i| if i < n { 1.0 } else { 0.0 }).collect();
        let id = ctx.vector(&kinds)?;
        let mut s = Ida {
            data: Box::new(UserData {
                program,
                non_finite: None,
                matrix,
                weights: Weights::new(settings, w),
            }),
            y,
            yp,
            id,
            direct: None,
            mem: std::ptr::null_mut(),
            max_steps: settings.max_steps,
            ctx,
        };
        // SAFETY: plain SUNDIALS set-up calls on objects owned by `s`; every pointer is
        // checked for null before use, and the boxed user data outlives the IDA memory
        // that points to it (`Drop` frees that memory first).
        unsafe {
            s.mem = sun::IDACreate(s.ctx.0);
            if s.mem.is_null() {
                return Err(setup_failure("the integrator", -1, None));
            }
            check(
                "the initial state",
                sun::IDAInit(
                    s.mem,
                    Some(residual_callback),
                    settings.start,
                    s.y.0,
                    s.yp.0,
                ),
            )?;
            check(
                "the tolerances",
                sun::IDASStolerances(s.mem, settings.rtol, settings.atol),
            )?;
            check(
                "the differential and algebraic variables",
                sun::IDASetId(s.mem, s.id.0),
            )?;
            // The algebraic variables are functions of the states: their accuracy follows
            // from the states', and an error test on them only shrinks the steps.
            check("the error test", sun::IDASetSuppressAlg(s.mem, 1))?;
            let direct = s.direct.insert(s.ctx.direct_solver(&s.y, &s.data.matrix)?);
            check(
                "the linear solver",
                sun::IDASetLinearSolver(s.mem, direct.linear, direct.matrix),
            )?;
            check(
                "the Jacobian",
                sun::IDASetJacFn(s.mem, Some(jacobian_callback)),
            )?;
            let data: *mut UserData = &mut *s.data;
            check("the user data", sun::IDASetUserData(s.mem, data.cast()))?;
            if s.data.weights.is_some() {
                check(
                    "the error weights",
                    sun::IDAWFtolerances(s.mem, Some(weights_callback)),
                )?;
            }
            check(
                "the step limit",
                sun::IDASetMaxNumSteps(s.mem, settings.max_steps),
            )?;
            if let Some(h) = settings.max_step {
                check("the largest step", sun::IDASetMaxStep(s.mem, h))?;
            }
            check("the stop time", sun::IDASetStopTime(s.mem, settings.stop))?;
            let events = s.data.program.event_count();
            if events > 0 {
                check(
                    "the event functions",
                    sun::IDARootInit(s.mem, events as c_int, Some(root_callback)),
                )?;
                check("the event warnings", sun::IDASetNoInactiveRootWarn(s.mem))?;
            }
            // The start is consistent already; IDACalcIC confirms it to IDA's own tolerance.
            let first = settings
                .output_times()
                .get(1)
                .copied()
                .unwrap_or(settings.stop);
            let flag = sun::IDACalcIC(s.mem, sun::IDA_YA_YDP_INIT, first);
            if flag < 0 {
                return Err(s.failure(flag));
            }
            check(
                "the consistent start",
                sun::IDAGetConsistentIC(s.mem, s.y.0, s.yp.0),
            )?;
        }
        Ok(s)
    }

    /// Explains a failed call: when, which variable and why, with the worst residual.
    fn failure(&mut self, flag: c_int) -> Failure {
        let (n, w) = (self.data.program.n, self.data.program.width());
        let (mut time, mut step) = (0.0, 0.0);
        let mut state = None;
        if let (Ok(errors), Ok(weights)) = (
            self.ctx.vector(&vec![0.0; w]),
            self.ctx.vector(&vec![0.0; w]),
        ) {
            // SAFETY: valid IDA memory; the work vectors have the problem's length.
            unsafe {
                sun::IDAGetCurrentTime(self.mem, &mut time);
                sun::IDAGetLastStep(self.mem, &mut step);
                if sun::IDAGetEstLocalErrors(self.mem, errors.0) >= 0
                    && sun::IDAGetErrWeights(self.mem, weights.0) >= 0
                {
                    state = largest_weighted(&errors.slice()[..n], &weights.slice()[..n]);
                }
            }
        }
        let y = self.y.slice().to_vec();
        let mut g = vec![0.0; self.data.program.m];
        self.data.program.residuals(time, &y, &mut g);
        let residual = g
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map(|(k, v)| (k, *v));
        let mut point = None;
        if let Some((t, i, y)) = self.data.non_finite.clone() {
            point = Some(y.into_boxed_slice());
            time = t;
            if i < n {
                state = Some(i);
            }
        }
        Failure {
            time,
            step,
            flag: name(flag),
            // A value that was not a number is why, whatever the flag says.
            cause: if point.is_some() {
                "a derivative or residual is not a finite number (a division by zero, or a function outside its domain such as the square root of a negative value): the step shrank until the solver gave up".to_string()
            } else {
                cause(flag, self.max_steps)
            },
            state,
            residual,
            point,
        }
    }
}

fn unsettled(time: f64, u: super::newton::Unsettled) -> Failure {
    Failure {
        time,
        step: 0.0,
        flag: "no consistent start".to_string(),
        cause: "Newton's method found no values of the algebraic loop's unknowns that satisfy its equations".to_string(),
        state: None,
        residual: Some((u.variable, u.residual)),
        point: None,
    }
}

impl Stepper for Ida<'_> {
    fn program(&mut self) -> &mut Program {
        self.data.program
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
        let flag = unsafe { sun::IDASolve(self.mem, tout, &mut t, self.y.0, self.yp.0, task) };
        if flag < 0 {
            return Err(self.failure(flag));
        }
        // IDA interpolates to `tout`, which is accurate for the states but not for strongly
        // nonlinear algebraic variables: settle those again at the returned states. (The
        // returned vector is IDA's output only; its own history is untouched.)
        let mut y = self.y.slice().to_vec();
        if settle(self.data.program, t, &mut y).is_ok() {
            self.y.slice_mut().copy_from_slice(&y);
        }
        Ok(Step {
            time: t,
            root: flag == sun::IDA_ROOT_RETURN,
        })
    }

    fn roots(&mut self, found: &mut [i32]) {
        // SAFETY: `found` has one slot per event function.
        unsafe { sun::IDAGetRootInfo(self.mem, found.as_mut_ptr()) };
    }

    fn restart(&mut self, t: f64) -> Result<(), Failure> {
        // The algebraic variables may jump at an event: settle them again, then restart
        // from a consistent point.
        let n = self.data.program.n;
        let mut y = self.y.slice().to_vec();
        settle(self.data.program, t, &mut y).map_err(|u| unsettled(t, u))?;
        let mut yp = vec![0.0; y.len()];
        self.data.program.rhs(t, &y, &mut yp[..n]);
        self.y.slice_mut().copy_from_slice(&y);
        self.yp.slice_mut().copy_from_slice(&yp);
        // SAFETY: valid memory and vectors.
        check("the restart after an event", unsafe {
            sun::IDAReInit(self.mem, t, self.y.0, self.yp.0)
        })
    }

    fn set_stop_time(&mut self, t: f64) -> Result<(), Failure> {
        // SAFETY: valid IDA memory.
        check("the stop time", unsafe { sun::IDASetStopTime(self.mem, t) })
    }

    fn stats(&self) -> Stats {
        let mut s = Stats::default();
        // SAFETY: counters of a valid IDA memory, written into locals.
        unsafe {
            sun::IDAGetNumSteps(self.mem, &mut s.steps);
            sun::IDAGetNumResEvals(self.mem, &mut s.rhs_evals);
            sun::IDAGetNumJacEvals(self.mem, &mut s.jacobian_evals);
        }
        s
    }
}
