//! What CVODE and IDA do alike, written once: the set-up they share, their counters, stop
//! time and roots, and the explanation of a failure (when, which variable, why). Each
//! integrator names its own calls in an [`Api`].

use super::sundials::{flag_name, largest_weighted, setup_failure, Context, DirectSolver};
use super::{Failure, Settings, Stats};
use std::ffi::{c_char, c_int, c_long, c_void};
use sundials_sys as sun;

type Mem = *mut c_void;
type Get<T> = unsafe extern "C" fn(Mem, *mut T) -> c_int;
type Set<T> = unsafe extern "C" fn(Mem, T) -> c_int;

/// One integrator's versions of the calls both have.
pub struct Api {
    pub flag_name: unsafe extern "C" fn(c_long) -> *mut c_char,
    pub free: unsafe extern "C" fn(*mut Mem),
    pub ss_tolerances: unsafe extern "C" fn(Mem, f64, f64) -> c_int,
    pub wf_tolerances: Set<sun::CVEwtFn>,
    pub set_linear_solver: unsafe extern "C" fn(Mem, sun::SUNLinearSolver, sun::SUNMatrix) -> c_int,
    pub set_user_data: Set<*mut c_void>,
    pub set_max_num_steps: Set<c_long>,
    pub set_max_step: Set<f64>,
    pub set_stop_time: Set<f64>,
    pub set_no_inactive_root_warn: unsafe extern "C" fn(Mem) -> c_int,
    pub current_time: Get<f64>,
    pub last_step: Get<f64>,
    pub local_errors: Set<sun::N_Vector>,
    pub err_weights: Set<sun::N_Vector>,
    pub root_info: Get<c_int>,
    /// The interpolant's `k`-th derivative at a time within the last step.
    pub dky: unsafe extern "C" fn(Mem, f64, c_int, sun::N_Vector) -> c_int,
    pub steps: Get<c_long>,
    pub rhs_evals: Get<c_long>,
    pub jacobian_evals: Get<c_long>,
    /// What a failure flag means here and what usually causes it, given the step limit.
    pub cause: fn(c_int, i64) -> String,
}

/// Why, whatever the flag says, when a value was not a number.
const NOT_FINITE: &str = "a derivative or residual is not a finite number (a division by zero, or a function outside its domain such as the square root of a negative value): the step shrank until the solver gave up";

/// An integrator's memory, freed on drop (declare it before what it uses: the user data,
/// vectors, linear solver and context).
pub struct Memory {
    mem: Mem,
    api: &'static Api,
    /// The step limit between output times, for messages.
    max_steps: i64,
    /// The start time, and how far after it the first output time is, for messages.
    start: f64,
    first_gap: f64,
}

/// A first output time this far after the start makes the solver's first step, which is
/// at least about 2e-14 of it, too long for most models.
const FAR_OFF: f64 = 1e9;

impl Drop for Memory {
    fn drop(&mut self) {
        // SAFETY: made by the integrator's constructor, checked non-null in `new`, freed
        // once.
        unsafe { (self.api.free)(&mut self.mem) };
    }
}

impl Memory {
    /// Takes ownership of what `CVodeCreate` or `IDACreate` returned, for a run with
    /// these settings.
    pub fn new(mem: Mem, api: &'static Api, settings: &Settings) -> Result<Memory, Failure> {
        if mem.is_null() {
            return Err(setup_failure("the integrator", -1, None));
        }
        let first_gap = match &settings.times {
            Some(times) => times
                .iter()
                .find(|&&t| t > settings.start)
                .map_or(0.0, |t| t - settings.start),
            None => settings.interval.min(settings.stop - settings.start),
        };
        Ok(Memory {
            mem,
            api,
            max_steps: settings.max_steps,
            start: settings.start,
            first_gap,
        })
    }

    pub fn raw(&self) -> Mem {
        self.mem
    }

    /// Turns a negative set-up flag into a failure, named by the integrator's flag names.
    pub fn check(&self, what: &str, flag: c_int) -> Result<(), Failure> {
        if flag < 0 {
            let name = flag_name(flag, self.api.flag_name);
            Err(setup_failure(what, flag, Some(name)))
        } else {
            Ok(())
        }
    }

    /// The set-up both share, after the integrator's `Init`: tolerances (or the error
    /// weights' callback), the linear solver, the user data, the step limits, the stop
    /// time, and quiet about relations on their edge when there are `events`.
    ///
    /// # Safety
    /// `data` must stay valid for as long as this memory; `weights`, when given, must
    /// read that user data as its own.
    pub unsafe fn configure(
        &self,
        settings: &Settings,
        direct: &DirectSolver,
        data: *mut c_void,
        weights: sun::CVEwtFn,
        events: usize,
    ) -> Result<(), Failure> {
        let (api, mem) = (self.api, self.mem);
        // SAFETY: set-up calls on valid memory with objects that outlive it (the caller's
        // promise for `data`; `direct` is dropped after this memory).
        unsafe {
            self.check(
                "the tolerances",
                (api.ss_tolerances)(mem, settings.rtol, settings.atol),
            )?;
            self.check(
                "the linear solver",
                (api.set_linear_solver)(mem, direct.linear, direct.matrix),
            )?;
            self.check("the user data", (api.set_user_data)(mem, data))?;
            if weights.is_some() {
                self.check("the error weights", (api.wf_tolerances)(mem, weights))?;
            }
            self.check(
                "the step limit",
                (api.set_max_num_steps)(mem, settings.max_steps),
            )?;
            if let Some(h) = settings.max_step {
                self.check("the largest step", (api.set_max_step)(mem, h))?;
            }
            self.set_stop_time(settings.stop)?;
            if events > 0 {
                // Relations on their edge at the start are watched by the driver.
                self.check("the event warnings", (api.set_no_inactive_root_warn)(mem))?;
            }
        }
        Ok(())
    }

    pub fn set_stop_time(&self, t: f64) -> Result<(), Failure> {
        // SAFETY: valid memory.
        self.check("the stop time", unsafe {
            (self.api.set_stop_time)(self.mem, t)
        })
    }

    /// Where the last internal step began: the interpolant holds from there on.
    pub fn step_start(&self) -> f64 {
        let (mut time, mut step) = (f64::NAN, f64::NAN);
        // SAFETY: counters of valid memory, written into locals.
        unsafe {
            (self.api.current_time)(self.mem, &mut time);
            (self.api.last_step)(self.mem, &mut step);
        }
        time - step
    }

    /// The interpolated `y(t)`, within the last step, into `y` (the problem's length);
    /// false where the solver cannot give it.
    pub fn interpolate(&self, ctx: &Context, t: f64, y: &mut [f64]) -> bool {
        let Ok(v) = ctx.vector(y) else {
            return false;
        };
        // SAFETY: valid memory and a vector of the problem's length.
        let ok = unsafe { (self.api.dky)(self.mem, t, 0, v.0) >= 0 };
        y.copy_from_slice(v.slice());
        ok
    }

    /// Which event functions crossed zero at the last root, and in which direction.
    pub fn roots(&self, found: &mut [i32]) {
        // SAFETY: `found` has one slot per event function given to the root finder.
        unsafe { (self.api.root_info)(self.mem, found.as_mut_ptr()) };
    }

    pub fn stats(&self) -> Stats {
        let mut s = Stats::default();
        // SAFETY: counters of valid memory, written into locals.
        unsafe {
            (self.api.steps)(self.mem, &mut s.steps);
            (self.api.rhs_evals)(self.mem, &mut s.rhs_evals);
            (self.api.jacobian_evals)(self.mem, &mut s.jacobian_evals);
        }
        s
    }

    /// Explains a failed call on a problem `width` wide: when, the last step, and which of
    /// the first `states` variables has the largest weighted local error (or, without an
    /// estimate, the one `blame(t, weights)` picks). A value that was not finite, seen by
    /// a callback, names the variable and the point instead.
    pub fn failure(
        &self,
        ctx: &Context,
        flag: c_int,
        width: usize,
        states: usize,
        non_finite: Option<(f64, usize, Vec<f64>)>,
        blame: impl FnOnce(f64, &[f64]) -> Option<usize>,
    ) -> Failure {
        let (mut time, mut step) = (0.0, 0.0);
        let mut state = None;
        let mut weights = vec![1.0; width];
        if let (Ok(errors), Ok(w)) = (ctx.vector(&vec![0.0; width]), ctx.vector(&vec![0.0; width]))
        {
            // SAFETY: valid memory; the work vectors have the problem's width.
            unsafe {
                (self.api.current_time)(self.mem, &mut time);
                (self.api.last_step)(self.mem, &mut step);
                if (self.api.local_errors)(self.mem, errors.0) >= 0
                    && (self.api.err_weights)(self.mem, w.0) >= 0
                {
                    weights.copy_from_slice(w.slice());
                    state = largest_weighted(&errors.slice()[..states], &w.slice()[..states]);
                }
            }
        }
        if state.is_none() {
            state = blame(time, &weights);
        }
        let point = non_finite.map(|(t, i, y)| {
            time = t;
            if i < states {
                state = Some(i);
            }
            y.into_boxed_slice()
        });
        let mut cause = if point.is_some() {
            NOT_FINITE.to_string()
        } else {
            (self.api.cause)(flag, self.max_steps)
        };
        if time == self.start && self.first_gap >= FAR_OFF {
            cause.push_str(&format!(
                "; or the first output time, {} after the start, is so far off that the \
                 solver's first step is too long: give a shorter --interval or --stop",
                crate::symbolic::format_number(self.first_gap)
            ));
        }
        Failure {
            time,
            step,
            flag: flag_name(flag, self.api.flag_name),
            cause,
            state,
            residual: None,
            point,
        }
    }
}
