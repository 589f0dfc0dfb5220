//! CVODE (BDF or Adams, Newton, dense direct solver, analytic Jacobian) for a program
//! without algebraic variables.

use super::driver::{Step, Stepper};
use super::sundials::{
    self, flag_name, guarded, largest_weighted, setup_failure, slice, write_jacobian, Context,
    DirectSolver, Vector, Weights,
};
use super::{Failure, Matrix, Method, OdeSystem, Settings, Stats};
use crate::compile::Program;
use std::ffi::{c_int, c_void};
use sundials_sys as sun;

/// What the callbacks see through CVODE's user-data pointer.
struct UserData<'a, S: OdeSystem> {
    program: &'a mut S,
    /// The first state whose derivative was not finite, and when.
    non_finite: Option<(f64, usize, Vec<f64>)>,
    /// The linear solver's matrix.
    matrix: Matrix,
    /// Error weights scaled by each variable's size, unless `--atol` was given.
    weights: Option<Weights>,
}

pub struct Cvode<'a, S: OdeSystem = Program> {
    /// Boxed so that the pointer CVODE keeps stays valid.
    data: Box<UserData<'a, S>>,
    y: Vector,
    direct: Option<DirectSolver>,
    mem: *mut c_void,
    max_steps: i64,
    ctx: Context,
}

impl<S: OdeSystem> Drop for Cvode<'_, S> {
    fn drop(&mut self) {
        if !self.mem.is_null() {
            // SAFETY: created by the solver's constructor in `new` and freed once, before
            // the linear solver, the vectors and the context it uses (dropped after this).
            unsafe { sun::CVodeFree(&mut self.mem) };
        }
    }
}

fn name(flag: c_int) -> String {
    flag_name(flag, sun::CVodeGetReturnFlagName)
}

fn check(what: &str, flag: c_int) -> Result<(), Failure> {
    sundials::check(what, flag, sun::CVodeGetReturnFlagName)
}

fn cause(flag: c_int, max_steps: i64) -> String {
    match flag {
        sun::CV_TOO_MUCH_WORK => format!(
            "more than {max_steps} steps before the next output time: the model is very stiff or oscillates very fast there, or a state grows without bound"
        ),
        sun::CV_TOO_MUCH_ACC => "the requested accuracy cannot be reached in floating point: loosen --rtol or --atol".to_string(),
        sun::CV_ERR_FAILURE => "the error test failed repeatedly at the smallest step: a state blows up, or a law jumps or kinks here".to_string(),
        sun::CV_CONV_FAILURE => "the Newton iteration failed repeatedly: a law is discontinuous or the model is singular here".to_string(),
        sun::CV_RHSFUNC_FAIL | sun::CV_FIRST_RHSFUNC_ERR | sun::CV_REPTD_RHSFUNC_ERR | sun::CV_UNREC_RHSFUNC_ERR => {
            "a state derivative is not a finite number (a division by zero, or a function outside its domain)".to_string()
        }
        sun::CV_TOO_CLOSE => "the start and stop times are too close together".to_string(),
        sun::CV_ILL_INPUT => "the solver refused its input: a tolerance too small for floating point (an --rtol below about 1e-15), or a step that fell below what the time can resolve".to_string(),
        _ => "the solver stopped".to_string(),
    }
}

extern "C" fn rhs_callback<S: OdeSystem>(
    t: f64,
    y: sun::N_Vector,
    ydot: sun::N_Vector,
    data: *mut c_void,
) -> c_int {
    guarded(|| {
        // SAFETY: `data` is the boxed `UserData` that `Cvode` registered and keeps alive;
        // CVODE passes valid vectors of the problem's length.
        let (data, y, ydot) = unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let n = data.program.n();
            (data, &*slice(y, n), slice(ydot, n))
        };
        match data.program.rhs(t, y, ydot) {
            None => 0,
            Some(i) => {
                if data.non_finite.is_none() {
                    data.non_finite = Some((t, i, y.to_vec()));
                }
                1 // recoverable: CVODE retries with a smaller step
            }
        }
    })
}

extern "C" fn weights_callback<S: OdeSystem>(
    y: sun::N_Vector,
    ewt: sun::N_Vector,
    data: *mut c_void,
) -> c_int {
    guarded(|| {
        // SAFETY: as in `rhs_callback`; `ewt` has the problem's length.
        let (data, y, ewt) = unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let n = data.program.n();
            (data, &*slice(y, n), slice(ewt, n))
        };
        match &mut data.weights {
            Some(w) => {
                w.fill(y, ewt);
                0
            }
            None => -1,
        }
    })
}

extern "C" fn root_callback<S: OdeSystem>(
    t: f64,
    y: sun::N_Vector,
    gout: *mut f64,
    data: *mut c_void,
) -> c_int {
    guarded(|| {
        // SAFETY: as in `rhs_callback`; `gout` has room for the number of event functions
        // given to CVodeRootInit.
        unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let out = std::slice::from_raw_parts_mut(gout, data.program.event_count());
            let n = data.program.n();
            data.program.gaps(t, &*slice(y, n), out);
        }
        0
    })
}

#[allow(clippy::too_many_arguments)]
extern "C" fn jacobian_callback<S: OdeSystem>(
    t: f64,
    y: sun::N_Vector,
    _fy: sun::N_Vector,
    jac: sun::SUNMatrix,
    data: *mut c_void,
    _tmp1: sun::N_Vector,
    _tmp2: sun::N_Vector,
    _tmp3: sun::N_Vector,
) -> c_int {
    guarded(|| {
        // SAFETY: as in `rhs_callback`; `jac` is the n×n matrix of `data.matrix`'s kind
        // attached in `new`, and the entries come from the pattern it was made for.
        unsafe {
            let data = &mut *data.cast::<UserData<S>>();
            let n = data.program.n();
            let y = &*slice(y, n);
            let mut finite = true;
            let program = &mut data.program;
            write_jacobian(jac, n, &data.matrix, |set| {
                program.jacobian(t, y, &mut |i, j, v| {
                    finite &= v.is_finite();
                    set(i, j, v);
                })
            });
            if finite {
                0
            } else {
                1
            }
        }
    })
}

impl<'a, S: OdeSystem> Cvode<'a, S> {
    /// With a direct linear solver over the matrix given.
    pub fn new(
        program: &'a mut S,
        y0: &[f64],
        settings: &Settings,
        matrix: Matrix,
    ) -> Result<Cvode<'a, S>, Failure> {
        let ctx = Context::new()?;
        let y = ctx.vector(y0)?;
        let mut s = Cvode {
            data: Box::new(UserData {
                program,
                non_finite: None,
                matrix,
                weights: Weights::new(settings, y0.len()),
            }),
            y,
            direct: None,
            mem: std::ptr::null_mut(),
            max_steps: settings.max_steps,
            ctx,
        };
        let method = match settings.method {
            Method::Bdf => sun::CV_BDF,
            Method::Adams => sun::CV_ADAMS,
        };
        // SAFETY: plain SUNDIALS set-up calls on objects owned by `s`; every pointer is
        // checked for null before use, and the boxed user data outlives the CVODE memory
        // that points to it (`Drop` frees that memory first).
        unsafe {
            s.mem = sun::CVodeCreate(method, s.ctx.0);
            if s.mem.is_null() {
                return Err(setup_failure("the integrator", -1, None));
            }
            check(
                "the initial state",
                sun::CVodeInit(s.mem, Some(rhs_callback::<S>), settings.start, s.y.0),
            )?;
            check(
                "the tolerances",
                sun::CVodeSStolerances(s.mem, settings.rtol, settings.atol),
            )?;
            let direct = s.direct.insert(s.ctx.direct_solver(&s.y, &s.data.matrix)?);
            check(
                "the linear solver",
                sun::CVodeSetLinearSolver(s.mem, direct.linear, direct.matrix),
            )?;
            check(
                "the Jacobian",
                sun::CVodeSetJacFn(s.mem, Some(jacobian_callback::<S>)),
            )?;
            let data: *mut UserData<S> = &mut *s.data;
            check("the user data", sun::CVodeSetUserData(s.mem, data.cast()))?;
            if s.data.weights.is_some() {
                check(
                    "the error weights",
                    sun::CVodeWFtolerances(s.mem, Some(weights_callback::<S>)),
                )?;
            }
            check(
                "the step limit",
                sun::CVodeSetMaxNumSteps(s.mem, settings.max_steps),
            )?;
            if let Some(h) = settings.max_step {
                check("the largest step", sun::CVodeSetMaxStep(s.mem, h))?;
            }
            // A failure is reported once, as a diagnostic; no "t + h = t" warnings.
            check("the warning limit", sun::CVodeSetMaxHnilWarns(s.mem, -1))?;
            check("the stop time", sun::CVodeSetStopTime(s.mem, settings.stop))?;
            let events = s.data.program.event_count();
            if events > 0 {
                check(
                    "the event functions",
                    sun::CVodeRootInit(s.mem, events as c_int, Some(root_callback::<S>)),
                )?;
                // Relations on their edge at the start are watched by the driver.
                check("the event warnings", sun::CVodeSetNoInactiveRootWarn(s.mem))?;
            }
        }
        Ok(s)
    }

    /// Explains a failed `CVode` call: when, which state and why.
    fn failure(&mut self, flag: c_int) -> Failure {
        let n = self.data.program.n();
        let (mut time, mut step) = (0.0, 0.0);
        let mut state = None;
        let mut weights = vec![1.0; n];
        if let (Ok(errors), Ok(w)) = (
            self.ctx.vector(&vec![0.0; n]),
            self.ctx.vector(&vec![0.0; n]),
        ) {
            // SAFETY: valid CVODE memory; the work vectors have the problem's length.
            unsafe {
                sun::CVodeGetCurrentTime(self.mem, &mut time);
                sun::CVodeGetLastStep(self.mem, &mut step);
                if sun::CVodeGetEstLocalErrors(self.mem, errors.0) >= 0
                    && sun::CVodeGetErrWeights(self.mem, w.0) >= 0
                {
                    weights.copy_from_slice(w.slice());
                    state = largest_weighted(errors.slice(), w.slice());
                }
            }
        }
        if state.is_none() {
            // No error estimate to go by: blame the state changing fastest (in its own scale).
            let mut derivative = vec![0.0; n];
            let y = self.y.slice().to_vec();
            self.data.program.rhs(time, &y, &mut derivative);
            state = largest_weighted(&derivative, &weights);
        }
        let mut point = None;
        if let Some((t, i, y)) = self.data.non_finite.clone() {
            point = Some(y.into_boxed_slice());
            time = t;
            state = Some(i);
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
            residual: None,
            point,
        }
    }
}

impl<S: OdeSystem> Cvode<'_, S> {
    pub fn y(&self) -> &[f64] {
        self.y.slice()
    }

    pub fn advance(&mut self, tout: f64, one_step: bool) -> Result<Step, Failure> {
        let mut t = tout;
        let task = if one_step {
            sun::CV_ONE_STEP
        } else {
            sun::CV_NORMAL
        };
        // SAFETY: a fully set-up CVODE memory and state vector.
        let flag = unsafe { sun::CVode(self.mem, tout, self.y.0, &mut t, task) };
        if flag < 0 {
            return Err(self.failure(flag));
        }
        Ok(Step {
            time: t,
            root: flag == sun::CV_ROOT_RETURN,
        })
    }

    pub fn roots(&mut self, found: &mut [i32]) {
        // SAFETY: `found` has one slot per event function.
        unsafe { sun::CVodeGetRootInfo(self.mem, found.as_mut_ptr()) };
    }

    pub fn restart(&mut self, t: f64) -> Result<(), Failure> {
        // SAFETY: valid memory and vector; a restart after a discontinuity.
        check("the restart after an event", unsafe {
            sun::CVodeReInit(self.mem, t, self.y.0)
        })
    }

    pub fn set_stop_time(&mut self, t: f64) -> Result<(), Failure> {
        // SAFETY: valid CVODE memory.
        check("the stop time", unsafe {
            sun::CVodeSetStopTime(self.mem, t)
        })
    }

    pub fn stats(&self) -> Stats {
        let mut s = Stats::default();
        // SAFETY: counters of a valid CVODE memory, written into locals.
        unsafe {
            sun::CVodeGetNumSteps(self.mem, &mut s.steps);
            sun::CVodeGetNumRhsEvals(self.mem, &mut s.rhs_evals);
            sun::CVodeGetNumJacEvals(self.mem, &mut s.jacobian_evals);
        }
        s
    }
}

impl Stepper for Cvode<'_, Program> {
    fn program(&mut self) -> &mut Program {
        self.data.program
    }

    fn y(&self) -> &[f64] {
        Cvode::y(self)
    }

    fn advance(&mut self, tout: f64, one_step: bool) -> Result<Step, Failure> {
        Cvode::advance(self, tout, one_step)
    }

    fn roots(&mut self, found: &mut [i32]) {
        Cvode::roots(self, found)
    }

    fn restart(&mut self, t: f64) -> Result<(), Failure> {
        Cvode::restart(self, t)
    }

    fn set_stop_time(&mut self, t: f64) -> Result<(), Failure> {
        Cvode::set_stop_time(self, t)
    }

    fn stats(&self) -> Stats {
        Cvode::stats(self)
    }
}
