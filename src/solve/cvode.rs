//! CVODE (BDF, Newton, dense direct solver, analytic Jacobian) over an [`OdeProgram`].

use super::{Event, Failure, Method, Run, Settings};
use crate::compile::OdeProgram;
use std::ffi::{c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use sundials_sys as sun;

/// What the callbacks see through CVODE's user-data pointer.
struct UserData<'a> {
    program: &'a mut OdeProgram,
    /// The first state whose derivative was not finite, and when.
    non_finite: Option<(f64, usize)>,
}

/// Owns the SUNDIALS objects and frees them on every path out.
struct Solver {
    ctx: sun::SUNContext,
    y: sun::N_Vector,
    matrix: sun::SUNMatrix,
    linear: sun::SUNLinearSolver,
    mem: *mut c_void,
}

impl Drop for Solver {
    fn drop(&mut self) {
        // SAFETY: each pointer was created by the matching SUNDIALS constructor in
        // `integrate`, is freed exactly once here, and null pointers are skipped.
        unsafe {
            if !self.mem.is_null() {
                sun::CVodeFree(&mut self.mem);
            }
            if !self.linear.is_null() {
                sun::SUNLinSolFree(self.linear);
            }
            if !self.matrix.is_null() {
                sun::SUNMatDestroy(self.matrix);
            }
            if !self.y.is_null() {
                sun::N_VDestroy(self.y);
            }
            if !self.ctx.is_null() {
                sun::SUNContext_Free(&mut self.ctx);
            }
        }
    }
}

/// A setup call failed: bgl handed CVODE something it rejects.
fn setup_failure(what: &str, flag: c_int) -> Failure {
    Failure {
        time: 0.0,
        step: 0.0,
        flag: flag_name(flag),
        cause: format!("CVODE rejected {what}"),
        state: None,
    }
}

fn check(what: &str, flag: c_int) -> Result<(), Failure> {
    if flag < 0 {
        Err(setup_failure(what, flag))
    } else {
        Ok(())
    }
}

fn flag_name(flag: c_int) -> String {
    // SAFETY: CVodeGetReturnFlagName returns a freshly malloc'd NUL-terminated string
    // (or null), which is copied and then freed here.
    unsafe {
        let p = sun::CVodeGetReturnFlagName(flag.into());
        if p.is_null() {
            return format!("flag {flag}");
        }
        let name = CStr::from_ptr(p).to_string_lossy().into_owned();
        libc_free(p.cast());
        name
    }
}

extern "C" {
    #[link_name = "free"]
    fn libc_free(p: *mut c_void);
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
        _ => "the solver stopped".to_string(),
    }
}

/// Borrows an N_Vector's data.
///
/// # Safety
/// `v` must be a valid serial N_Vector of length `n` that outlives the slice and is not
/// aliased mutably elsewhere while it is used.
unsafe fn slice<'a>(v: sun::N_Vector, n: usize) -> &'a mut [f64] {
    // SAFETY: guaranteed by the caller.
    unsafe { std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(v), n) }
}

extern "C" fn rhs_callback(
    t: f64,
    y: sun::N_Vector,
    ydot: sun::N_Vector,
    data: *mut c_void,
) -> c_int {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `data` is the `UserData` that `integrate` registered and keeps alive for
        // the whole integration; CVODE passes valid vectors of the problem's length.
        let (data, y, ydot) = unsafe {
            let data = &mut *data.cast::<UserData>();
            let n = data.program.n;
            (data, &*slice(y, n), slice(ydot, n))
        };
        match data.program.rhs(t, y, ydot) {
            None => 0,
            Some(i) => {
                data.non_finite.get_or_insert((t, i));
                1 // recoverable: CVODE retries with a smaller step
            }
        }
    }));
    result.unwrap_or(-1)
}

extern "C" fn root_callback(t: f64, y: sun::N_Vector, gout: *mut f64, data: *mut c_void) -> c_int {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: as in `rhs_callback`; `gout` has room for the number of event functions
        // bgl gave CVodeRootInit.
        unsafe {
            let data = &mut *data.cast::<UserData>();
            let n = data.program.n;
            let out = std::slice::from_raw_parts_mut(gout, data.program.event_count());
            data.program.gaps(t, &*slice(y, n), out);
        }
        0
    }));
    result.unwrap_or(-1)
}

#[allow(clippy::too_many_arguments)]
extern "C" fn jacobian_callback(
    t: f64,
    y: sun::N_Vector,
    _fy: sun::N_Vector,
    jac: sun::SUNMatrix,
    data: *mut c_void,
    _tmp1: sun::N_Vector,
    _tmp2: sun::N_Vector,
    _tmp3: sun::N_Vector,
) -> c_int {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: as in `rhs_callback`; `jac` is the n×n dense matrix bgl attached, whose
        // columns are contiguous arrays of n reals.
        unsafe {
            let data = &mut *data.cast::<UserData>();
            let n = data.program.n;
            let y = &*slice(y, n);
            let columns: Vec<*mut f64> = (0..n)
                .map(|j| sun::SUNDenseMatrix_Column(jac, j as i64))
                .collect();
            for &c in &columns {
                std::slice::from_raw_parts_mut(c, n).fill(0.0);
            }
            let mut finite = true;
            data.program.jacobian(t, y, |i, j, v| {
                finite &= v.is_finite();
                *columns[j].add(i) = v;
            });
            if finite {
                0
            } else {
                1
            }
        }
    }));
    result.unwrap_or(-1)
}

/// Integrates with CVODE; see [`super::run`].
pub fn integrate(
    program: &mut OdeProgram,
    y0: &[f64],
    settings: &Settings,
    mut record: impl FnMut(f64, &[f64]),
) -> Result<Run, Failure> {
    let n = program.n;
    let mut solver = Solver {
        ctx: std::ptr::null_mut(),
        y: std::ptr::null_mut(),
        matrix: std::ptr::null_mut(),
        linear: std::ptr::null_mut(),
        mem: std::ptr::null_mut(),
    };
    let mut data = UserData {
        program,
        non_finite: None,
    };
    // SAFETY: plain SUNDIALS set-up calls on objects owned by `solver`; every pointer is
    // checked for null before use, and `data` outlives the CVODE memory that points to it
    // (the `Solver` guard frees that memory before `data` goes out of scope).
    unsafe {
        check(
            "a context",
            sun::SUNContext_Create(sun::SUN_COMM_NULL, &mut solver.ctx),
        )?;
        // bgl reports failures itself; keep SUNDIALS from printing to stderr.
        sun::SUNContext_ClearErrHandlers(solver.ctx);
        solver.y = sun::N_VNew_Serial(n as i64, solver.ctx);
        if solver.y.is_null() {
            return Err(setup_failure("the state vector", -1));
        }
        slice(solver.y, n).copy_from_slice(y0);
        let method = match settings.method {
            Method::Bdf => sun::CV_BDF,
            Method::Adams => sun::CV_ADAMS,
        };
        solver.mem = sun::CVodeCreate(method, solver.ctx);
        if solver.mem.is_null() {
            return Err(setup_failure("the integrator", -1));
        }
        check(
            "the initial state",
            sun::CVodeInit(solver.mem, Some(rhs_callback), settings.start, solver.y),
        )?;
        check(
            "the tolerances",
            sun::CVodeSStolerances(solver.mem, settings.rtol, settings.atol),
        )?;
        solver.matrix = sun::SUNDenseMatrix(n as i64, n as i64, solver.ctx);
        solver.linear = sun::SUNLinSol_Dense(solver.y, solver.matrix, solver.ctx);
        if solver.matrix.is_null() || solver.linear.is_null() {
            return Err(setup_failure("the dense linear solver", -1));
        }
        check(
            "the linear solver",
            sun::CVodeSetLinearSolver(solver.mem, solver.linear, solver.matrix),
        )?;
        check(
            "the Jacobian",
            sun::CVodeSetJacFn(solver.mem, Some(jacobian_callback)),
        )?;
        check(
            "the user data",
            sun::CVodeSetUserData(solver.mem, (&mut data as *mut UserData).cast()),
        )?;
        check(
            "the step limit",
            sun::CVodeSetMaxNumSteps(solver.mem, settings.max_steps),
        )?;
        // A failure is reported once, as a diagnostic; no "t + h = t" warnings on the way.
        check(
            "the warning limit",
            sun::CVodeSetMaxHnilWarns(solver.mem, -1),
        )?;
        check(
            "the stop time",
            sun::CVodeSetStopTime(solver.mem, settings.stop),
        )?;
        let events = data.program.event_count();
        if events > 0 {
            check(
                "the event functions",
                sun::CVodeRootInit(solver.mem, events as c_int, Some(root_callback)),
            )?;
            // Relations on their edge at the start are handled below; no warning for them.
            check(
                "the event warnings",
                sun::CVodeSetNoInactiveRootWarn(solver.mem),
            )?;
        }
    }

    let mut run = Run::default();
    let mut row = vec![0.0; n + data.program.output_count()];
    let mut emit =
        |program: &mut OdeProgram, t: f64, y: &[f64], record: &mut dyn FnMut(f64, &[f64])| {
            row[..n].copy_from_slice(y);
            program.outputs(t, y, &mut row[n..]);
            record(t, &row);
        };
    data.program
        .init_modes(settings.start, y0, 1e-9 * (settings.stop - settings.start));
    emit(data.program, settings.start, y0, &mut record);
    if data.program.stopped(settings.start, y0) {
        run.stopped = Some(settings.start);
        return Ok(run);
    }
    let mut found = vec![0 as c_int; data.program.event_count()];
    // A relation that starts exactly on its edge (a cable at zero stretch) is watched one
    // internal step at a time until it leaves it: CVODE sees no sign change there.
    let mut on_edge = data.program.on_edge(settings.start, y0);
    for tout in settings.output_times().into_iter().skip(1) {
        loop {
            let mut t = settings.start;
            let task = if on_edge {
                // SAFETY: valid CVODE memory; the stop time keeps single steps inside the interval.
                check("the stop time", unsafe {
                    sun::CVodeSetStopTime(solver.mem, tout)
                })?;
                sun::CV_ONE_STEP
            } else {
                sun::CV_NORMAL
            };
            // SAFETY: `solver` holds a fully set-up CVODE memory and state vector.
            let flag = unsafe { sun::CVode(solver.mem, tout, solver.y, &mut t, task) };
            if flag < 0 {
                return Err(failure(&solver, &mut data, flag, settings));
            }
            // SAFETY: the state vector is valid and not borrowed elsewhere.
            let y = unsafe { slice(solver.y, n) };
            let mut changed = false;
            if flag == sun::CV_ROOT_RETURN {
                // SAFETY: `found` has one slot per event function.
                unsafe { sun::CVodeGetRootInfo(solver.mem, found.as_mut_ptr()) };
                for (k, &direction) in found.iter().enumerate().filter(|(_, d)| **d != 0) {
                    let value = data.program.cross(k, f64::from(direction));
                    run.events.push(Event {
                        time: t,
                        relation: k,
                        value,
                    });
                }
                changed = true;
            }
            // A relation may also have changed without a sign change CVODE could see.
            for (k, value) in data.program.resync_modes(t, y) {
                run.events.push(Event {
                    time: t,
                    relation: k,
                    value,
                });
                changed = true;
            }
            if on_edge && !data.program.on_edge(t, y) {
                on_edge = false;
                // SAFETY: valid CVODE memory.
                check("the stop time", unsafe {
                    sun::CVodeSetStopTime(solver.mem, settings.stop)
                })?;
            }
            if data.program.stopped(t, y) {
                emit(data.program, t, y, &mut record);
                run.stopped = Some(t);
                return Ok(finish(&solver, run));
            }
            if changed {
                // SAFETY: valid memory and vector; a restart after a discontinuity.
                check("the restart after an event", unsafe {
                    sun::CVodeReInit(solver.mem, t, solver.y)
                })?;
            }
            if flag != sun::CV_ROOT_RETURN && t >= tout {
                emit(data.program, tout, y, &mut record);
                break;
            }
        }
    }
    Ok(finish(&solver, run))
}

/// Adds the solver's counters to a finished run.
fn finish(solver: &Solver, mut run: Run) -> Run {
    let stats = &mut run.stats;
    // SAFETY: counters of a valid CVODE memory, written into locals.
    unsafe {
        sun::CVodeGetNumSteps(solver.mem, &mut stats.steps);
        sun::CVodeGetNumRhsEvals(solver.mem, &mut stats.rhs_evals);
        sun::CVodeGetNumJacEvals(solver.mem, &mut stats.jacobian_evals);
    }
    run
}

/// Explains a failed `CVode` call: when, which state and why.
fn failure(solver: &Solver, data: &mut UserData, flag: c_int, settings: &Settings) -> Failure {
    let n = data.program.n;
    let mut time = settings.start;
    let mut step = 0.0;
    let mut state = None;
    let mut weights_copy = vec![1.0; n];
    // SAFETY: valid CVODE memory; the two work vectors are created and destroyed here.
    unsafe {
        sun::CVodeGetCurrentTime(solver.mem, &mut time);
        sun::CVodeGetLastStep(solver.mem, &mut step);
        let errors = sun::N_VNew_Serial(n as i64, solver.ctx);
        let weights = sun::N_VNew_Serial(n as i64, solver.ctx);
        if !errors.is_null()
            && !weights.is_null()
            && sun::CVodeGetEstLocalErrors(solver.mem, errors) >= 0
            && sun::CVodeGetErrWeights(solver.mem, weights) >= 0
        {
            let (e, w) = (slice(errors, n), slice(weights, n));
            weights_copy.copy_from_slice(w);
            state = (0..n)
                .map(|i| (i, (e[i] * w[i]).abs()))
                .filter(|(_, v)| v.is_finite() && *v > 0.0)
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i);
        }
        if !errors.is_null() {
            sun::N_VDestroy(errors);
        }
        if !weights.is_null() {
            sun::N_VDestroy(weights);
        }
    }
    if state.is_none() {
        // No error estimate to go by: blame the state changing fastest (in its own scale).
        let mut derivative = vec![0.0; n];
        // SAFETY: the state vector is valid and not borrowed elsewhere.
        let y = unsafe { slice(solver.y, n) }.to_vec();
        data.program.rhs(time, &y, &mut derivative);
        state = (0..n)
            .map(|i| (i, (derivative[i] * weights_copy[i]).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i);
    }
    if let Some((t, i)) = data.non_finite {
        time = t;
        state = Some(i);
    }
    Failure {
        time,
        step,
        flag: flag_name(flag),
        cause: cause(flag, settings.max_steps),
        state,
    }
}
