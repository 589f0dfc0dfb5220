//! CVODE (BDF or Adams, Newton, a direct linear solver, analytic Jacobian) for a system
//! without algebraic variables.

use super::driver::{Step, Stepper};
use super::integrator::{Api, Memory};
use super::sundials::{
    guarded, largest_weighted, root_status, slice, write_jacobian, Context, DirectSolver, Vector,
    Weights, ROOT_FAILED,
};
use super::system::{HybridSystem, OdeSystem};
use super::{Failure, Matrix, Method, Settings, Stats};
use std::ffi::{c_int, c_void};
use sundials_sys as sun;

/// What the callbacks see through CVODE's user-data pointer.
struct UserData<'a, S: OdeSystem> {
    system: &'a mut S,
    /// The first state whose derivative was not finite, when, and the point.
    non_finite: Option<(f64, usize, Vec<f64>)>,
    /// The linear solver's matrix.
    matrix: Matrix,
    /// Error weights scaled by each variable's size, unless `--atol` was given.
    weights: Option<Weights>,
}

pub struct Cvode<'a, S: OdeSystem> {
    /// First, so that it is freed before what it points to.
    mem: Memory,
    /// Boxed so that the pointer CVODE keeps stays valid.
    data: Box<UserData<'a, S>>,
    y: Vector,
    _direct: DirectSolver,
    ctx: Context,
}

static API: Api = Api {
    flag_name: sun::CVodeGetReturnFlagName,
    free: sun::CVodeFree,
    ss_tolerances: sun::CVodeSStolerances,
    wf_tolerances: sun::CVodeWFtolerances,
    set_linear_solver: sun::CVodeSetLinearSolver,
    set_user_data: sun::CVodeSetUserData,
    set_max_num_steps: sun::CVodeSetMaxNumSteps,
    set_max_step: sun::CVodeSetMaxStep,
    set_stop_time: sun::CVodeSetStopTime,
    set_no_inactive_root_warn: sun::CVodeSetNoInactiveRootWarn,
    current_time: sun::CVodeGetCurrentTime,
    last_step: sun::CVodeGetLastStep,
    local_errors: sun::CVodeGetEstLocalErrors,
    err_weights: sun::CVodeGetErrWeights,
    root_info: sun::CVodeGetRootInfo,
    dky: sun::CVodeGetDky,
    steps: sun::CVodeGetNumSteps,
    rhs_evals: sun::CVodeGetNumRhsEvals,
    jacobian_evals: sun::CVodeGetNumJacEvals,
    cause,
};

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
        sun::CV_RTFUNC_FAIL => ROOT_FAILED.to_string(),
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
            let n = data.system.n();
            (data, &*slice(y, n), slice(ydot, n))
        };
        match data.system.rhs(t, y, ydot) {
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
            let n = data.system.n();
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
            let out = std::slice::from_raw_parts_mut(gout, data.system.event_count());
            let n = data.system.n();
            data.system.gaps(t, &*slice(y, n), out);
            root_status(t, out)
        }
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
            let n = data.system.n();
            let y = &*slice(y, n);
            let mut finite = true;
            let system = &mut data.system;
            write_jacobian(jac, n, &data.matrix, |set| {
                system.jacobian(t, y, &mut |i, j, v| {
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
        system: &'a mut S,
        y0: &[f64],
        settings: &Settings,
        matrix: Matrix,
    ) -> Result<Cvode<'a, S>, Failure> {
        let ctx = Context::new()?;
        let y = ctx.vector(y0)?;
        let direct = ctx.direct_solver(&y, &matrix)?;
        let method = match settings.method {
            Method::Bdf => sun::CV_BDF,
            Method::Adams => sun::CV_ADAMS,
        };
        // SAFETY: a new CVODE memory in a valid context, owned (and checked) by `Memory`.
        let mem = Memory::new(unsafe { sun::CVodeCreate(method, ctx.0) }, &API, settings)?;
        let mut s = Cvode {
            mem,
            data: Box::new(UserData {
                system,
                non_finite: None,
                matrix,
                weights: Weights::new(settings, y0.len()),
            }),
            y,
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
        let (mem, y) = (s.mem.raw(), s.y.0);
        // SAFETY: set-up calls on the memory and objects `s` owns; the boxed user data
        // outlives the memory that points to it (`mem` is dropped first).
        unsafe {
            s.mem.check(
                "the initial state",
                sun::CVodeInit(mem, Some(rhs_callback::<S>), settings.start, y),
            )?;
            s.mem
                .configure(settings, &s._direct, data.cast(), weights, events)?;
            s.mem.check(
                "the Jacobian",
                sun::CVodeSetJacFn(mem, Some(jacobian_callback::<S>)),
            )?;
            // A failure is reported once, as a diagnostic; no "t + h = t" warnings.
            s.mem
                .check("the warning limit", sun::CVodeSetMaxHnilWarns(mem, -1))?;
            if events > 0 {
                s.mem.check(
                    "the event functions",
                    sun::CVodeRootInit(mem, events as c_int, Some(root_callback::<S>)),
                )?;
            }
        }
        Ok(s)
    }

    /// Explains a failed `CVode` call: when, which state and why.
    fn failure(&mut self, flag: c_int) -> Failure {
        let n = self.data.system.n();
        let y = self.y.slice().to_vec();
        let system = &mut *self.data.system;
        let non_finite = self.data.non_finite.clone();
        self.mem
            .failure(&self.ctx, flag, n, n, non_finite, |t, weights| {
                // No error estimate to go by: blame the state changing fastest (in its own
                // scale).
                let mut derivative = vec![0.0; n];
                system.rhs(t, &y, &mut derivative);
                largest_weighted(&derivative, weights)
            })
    }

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
        let flag = unsafe { sun::CVode(self.mem.raw(), tout, self.y.0, &mut t, task) };
        if flag < 0 {
            return Err(self.failure(flag));
        }
        Ok(Step {
            time: t,
            root: flag == sun::CV_ROOT_RETURN,
        })
    }

    pub fn stats(&self) -> Stats {
        self.mem.stats()
    }
}

impl<S: HybridSystem> Stepper for Cvode<'_, S> {
    fn system(&mut self) -> &mut dyn HybridSystem {
        self.data.system
    }

    fn y(&self) -> &[f64] {
        Cvode::y(self)
    }

    fn advance(&mut self, tout: f64, one_step: bool) -> Result<Step, Failure> {
        Cvode::advance(self, tout, one_step)
    }

    fn roots(&mut self, found: &mut [i32]) {
        self.mem.roots(found)
    }

    fn step_start(&self) -> f64 {
        self.mem.step_start()
    }

    fn interpolate(&mut self, t: f64, y: &mut [f64]) -> bool {
        self.mem.interpolate(&self.ctx, t, y)
    }

    fn restart(&mut self, t: f64) -> Result<(), Failure> {
        // SAFETY: valid memory and vector; a restart after a discontinuity.
        self.mem.check("the restart after an event", unsafe {
            sun::CVodeReInit(self.mem.raw(), t, self.y.0)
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
