//! bgl in Python: a thin client of [`bgl::Session`]. A `Model` holds a session; its run
//! is prepared holding the interpreter, integrated without it (other Python threads run
//! meanwhile), and explained holding it again.

use bgl::diagnostics::Diagnostic;
use bgl::equations::Style;
use bgl::pipeline::{self, SimulationOptions};
use bgl::solve::Method;
use bgl::Session;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyException, PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    _bgl,
    ModelError,
    PyException,
    "A model that bgl cannot take, or a run that failed: the message is the rendered \
     diagnostic; `code` is the first one's code (`E0401`), `codes` all of them, `spans` \
     (file, start, end) byte ranges of their primary labels."
);

/// The error of `diagnostics`, rendered against the session's sources.
fn model_error(py: Python<'_>, session: &Session, diagnostics: &[Diagnostic]) -> PyErr {
    let text = bgl::diagnostics::render(diagnostics, session.sources(), false);
    let err = ModelError::new_err(text.trim_end().to_string());
    let value = err.value(py);
    let codes: Vec<String> = diagnostics.iter().map(|d| d.code.id()).collect();
    let spans: Vec<(String, u32, u32)> = diagnostics
        .iter()
        .flat_map(|d| d.labels.iter().filter(|l| l.primary))
        .map(|l| {
            let file = session.sources().get(l.span.file).name.clone();
            (file, l.span.start, l.span.end)
        })
        .collect();
    let _ = value.setattr("code", codes.first().cloned());
    let _ = value.setattr("codes", codes);
    let _ = value.setattr("spans", spans);
    err
}

/// A session that moves between threads whole, one at a time.
struct Exclusive(Session);

// SAFETY: a `Session` is not `Send` only because its expressions share subtrees through
// `Rc`. Every `Rc` of a session is owned by that session (none is handed out: what leaves
// it is copied into owned values), and bgl keeps none in thread-locals, so moving the
// whole session to another thread moves every count with it; the mutex around it lets one
// thread at a time touch it.
unsafe impl Send for Exclusive {}

/// A model: loaded from a file (`bgl.load`) or a text (`bgl.Model(text)`). Python
/// threads may share it: each call takes it in turn, and a run lets go of it (and of the
/// interpreter) while the solver works.
#[pyclass(module = "bgl")]
struct Model {
    session: std::sync::Mutex<Exclusive>,
}

impl Model {
    /// The state-space form at `at` (see [`operating_point`]), in the model's names.
    fn linearised(
        &self,
        py: Python<'_>,
        at: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(bgl::analysis::Linear, bgl::analysis::Numeric)> {
        let at = operating_point(at)?;
        let session = &self.session().0;
        session
            .linearise(&at, Style::Element)
            .map_err(|d| model_error(py, session, &d))
    }

    fn session(&self) -> std::sync::MutexGuard<'_, Exclusive> {
        // A panic inside bgl while it was held leaves nothing half-changed that a later
        // call could see: the session's operations are all or nothing.
        self.session.lock().unwrap_or_else(|e| e.into_inner())
    }
}

fn session_with(
    py: Python<'_>,
    load: impl FnOnce(&mut Session) -> bgl::diagnostics::Result<()>,
) -> PyResult<Model> {
    let mut session = Session::new();
    match load(&mut session) {
        Ok(()) => Ok(Model {
            session: std::sync::Mutex::new(Exclusive(session)),
        }),
        Err(d) => Err(model_error(py, &session, &d)),
    }
}

/// Loads a model file.
#[pyfunction]
fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Model> {
    session_with(py, |s| s.load_file(&path).map(|_| ()))
}

#[pymethods]
impl Model {
    /// A model from its text; `name` is the file name diagnostics show.
    #[new]
    #[pyo3(signature = (text, name = "model.bgl"))]
    fn new(py: Python<'_>, text: &str, name: &str) -> PyResult<Model> {
        session_with(py, |s| s.load_text(name, text).map(|_| ()))
    }

    /// The parameters and their values (the session's, after `set`).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let session = &self.session().0;
        let values = session
            .parameters()
            .map_err(|d| model_error(py, session, &d))?;
        let dict = PyDict::new(py);
        for (name, value) in values {
            dict.set_item(name, value)?;
        }
        Ok(dict)
    }

    /// Sets parameters by keyword: `m.set(v0=250, M=180)`.
    #[pyo3(signature = (**values))]
    fn set(&self, py: Python<'_>, values: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let mut guard = self.session();
        let session = &mut guard.0;
        for (name, value) in values.into_iter().flat_map(|d| d.iter()) {
            let name: String = name.extract()?;
            let value: f64 = value.extract()?;
            if let Err(d) = session.set(&name, value) {
                return Err(model_error(py, session, &[d]));
            }
        }
        Ok(())
    }

    /// The state equations as text: `style` is "element" (the model's names) or "campg"
    /// (CAMP-G's: states P5, Q2).
    #[pyo3(signature = (style = "element"))]
    fn equations(&self, py: Python<'_>, style: &str) -> PyResult<String> {
        let style = match style {
            "element" => Style::Element,
            "campg" => Style::Campg,
            other => {
                return Err(PyValueError::new_err(format!(
                    "style {other:?}: \"element\" or \"campg\""
                )))
            }
        };
        let session = &self.session().0;
        session
            .equations_text(style)
            .map_err(|d| model_error(py, session, &d))
    }

    /// The columns of a run after time: every state, then every output.
    #[getter]
    fn names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let session = &self.session().0;
        session.columns().map_err(|d| model_error(py, session, &d))
    }

    /// Simulates (CVODE, or IDA for a DAE) with the options of `bgl simulate`; other
    /// Python threads run meanwhile.
    #[pyo3(signature = (stop = None, interval = None, rtol = None, atol = None, max_step = None, method = "bdf"))]
    #[allow(clippy::too_many_arguments)]
    fn simulate(
        &self,
        py: Python<'_>,
        stop: Option<f64>,
        interval: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
        max_step: Option<f64>,
        method: &str,
    ) -> PyResult<Run> {
        let method = match method {
            "bdf" => Method::Bdf,
            "adams" => Method::Adams,
            other => {
                return Err(PyValueError::new_err(format!(
                    "method {other:?}: \"bdf\" or \"adams\""
                )))
            }
        };
        let options = SimulationOptions {
            stop,
            interval,
            rtol,
            atol,
            max_step,
            method,
            ..SimulationOptions::default()
        };
        // Prepared holding the session, run holding nothing, explained holding it again.
        let (prepared, names) = {
            let session = &self.session().0;
            let fail = |d: Vec<Diagnostic>| model_error(py, session, &d);
            (
                session.prepare(&options).map_err(fail)?,
                session.columns().map_err(fail)?,
            )
        };
        let width = names.len();
        let run_options = options.clone();
        let (ran, times, values) = py.detach(move || {
            let mut times = Vec::new();
            let mut values = Vec::new();
            let ran = pipeline::run_prepared(prepared, &run_options, &mut |t, row| {
                times.push(t);
                values.extend_from_slice(row);
                true
            });
            (ran, times, values)
        });
        let session = &self.session().0;
        let trajectory = session
            .conclude(&options, ran)
            .map_err(|d| model_error(py, session, &d))?;
        let a = session
            .analysis()
            .map_err(|d| model_error(py, session, &d))?;
        Ok(Run {
            names,
            width,
            times,
            values,
            warnings: bgl::diagnostics::render(&trajectory.warnings, session.sources(), false),
            title: a.model.name.clone(),
            units: bgl::report::column_units(&a.model),
            meta: trajectory,
        })
    }

    /// The state equations as LaTeX, for Jupyter: each printed by sympy (the equations
    /// in sympy's syntax come from `bgl equations --format json`); None without sympy.
    fn _repr_latex_(&self, py: Python<'_>) -> PyResult<Option<String>> {
        let Ok(sympy) = py.import("sympy") else {
            return Ok(None);
        };
        let json = {
            let session = &self.session().0;
            session
                .equations_json(Style::Element)
                .map_err(|d| model_error(py, session, &d))?
        };
        // Each identifier as a symbol named as the model names it (`spring.q`).
        let names = PyDict::new(py);
        if let Some(ids) = json["identifiers"].as_object() {
            for (id, name) in ids {
                let name = name.as_str().unwrap_or(id);
                names.set_item(id, sympy.getattr("Symbol")?.call1((name,))?)?;
            }
        }
        let latex = |text: &str| -> PyResult<String> {
            let kwargs = PyDict::new(py);
            kwargs.set_item("locals", &names)?;
            let e = sympy.getattr("sympify")?.call((text,), Some(&kwargs))?;
            sympy.getattr("latex")?.call1((e,))?.extract()
        };
        let symbol = |name: &str| -> PyResult<String> {
            sympy
                .getattr("latex")?
                .call1((sympy.getattr("Symbol")?.call1((name,))?,))?
                .extract()
        };
        let mut lines = Vec::new();
        for s in json["equations"].as_array().into_iter().flatten() {
            let (name, rhs) = (
                s["state"].as_str().unwrap_or(""),
                s["sympy"].as_str().unwrap_or("0"),
            );
            lines.push(format!("\\dot{{{}}} &= {}", symbol(name)?, latex(rhs)?));
        }
        for o in json["outputs"].as_array().into_iter().flatten() {
            let (name, e) = (
                o["name"].as_str().unwrap_or(""),
                o["sympy"].as_str().unwrap_or("0"),
            );
            lines.push(format!("{} &= {}", symbol(name)?, latex(e)?));
        }
        for g in json["algebraic"].as_array().into_iter().flatten() {
            lines.push(format!(
                "0 &= {}",
                latex(g["sympy"].as_str().unwrap_or("0"))?
            ));
        }
        Ok(Some(format!(
            "$$\\begin{{aligned}}\n{}\n\\end{{aligned}}$$",
            lines.join(" \\\\\n")
        )))
    }

    /// `x' = A x + B u`, `y = C x + D u` at an operating point (`"start"`, `"steady"`,
    /// or a time): a dict of A, B, C, D (numpy arrays) and the names of the states,
    /// inputs and outputs, as `bgl linear` gives them.
    #[pyo3(signature = (at = None))]
    fn linear<'py>(
        &self,
        py: Python<'py>,
        at: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (lin, num) = self.linearised(py, at)?;
        let table = PyDict::new(py);
        for (name, m) in [("A", &num.a), ("B", &num.b), ("C", &num.c), ("D", &num.d)] {
            let array =
                numpy::ndarray::Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]);
            table.set_item(name, array.into_pyarray(py))?;
        }
        table.set_item("states", lin.states.clone())?;
        table.set_item("inputs", lin.inputs.clone())?;
        table.set_item("outputs", lin.outputs.clone())?;
        Ok(table)
    }

    /// The transfer function from `input` to `output` (names as in `linear()`): a dict
    /// of `numerator` and `denominator` (coefficients, highest power first, as numpy and
    /// scipy.signal take them), `poles`, `zeros` (complex) and the static `gain`.
    #[pyo3(signature = (input, output, at = None))]
    fn tf<'py>(
        &self,
        py: Python<'py>,
        input: &str,
        output: &str,
        at: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (lin, num) = self.linearised(py, at)?;
        let unknown = |what: &str, name: &str, names: &[String]| {
            PyKeyError::new_err(format!(
                "no {what} {name:?}: the {what}s are {}",
                names.join(", ")
            ))
        };
        let i = lin
            .input(input)
            .ok_or_else(|| unknown("input", input, &lin.inputs))?;
        let o = lin
            .output(output)
            .ok_or_else(|| unknown("output", output, &lin.outputs))?;
        let h = bgl::analysis::transfer_function(&lin, &num, i, o, false)
            .map_err(|d| PyValueError::new_err(d.message))?;
        // Highest power first, without the zero coefficients above the polynomial's degree.
        let descending = |c: &[f64]| {
            let mut d: Vec<f64> = c.iter().rev().copied().collect();
            let leading = d
                .iter()
                .take_while(|v| **v == 0.0)
                .count()
                .min(d.len().saturating_sub(1));
            d.drain(..leading);
            d.into_pyarray(py)
        };
        let complex = |z: &[num_complex::Complex<f64>]| {
            z.iter()
                .map(|c| numpy::Complex64::new(c.re, c.im))
                .collect::<Vec<_>>()
                .into_pyarray(py)
        };
        let table = PyDict::new(py);
        table.set_item("numerator", descending(&h.numerator))?;
        table.set_item("denominator", descending(&h.denominator))?;
        table.set_item("poles", complex(&h.poles))?;
        table.set_item("zeros", complex(&h.zeros))?;
        table.set_item("gain", h.gain)?;
        Ok(table)
    }

    /// The bond graph as SVG, with its causal strokes (`bgl graph`); `expand` draws the
    /// components' insides.
    #[pyo3(signature = (expand = false))]
    fn graph(&self, py: Python<'_>, expand: bool) -> PyResult<String> {
        let session = &self.session().0;
        let a = session
            .analysis()
            .map_err(|d| model_error(py, session, &d))?;
        Ok(bgl::report::graph_svg(a, expand))
    }

    /// The bond graph, for Jupyter.
    fn _repr_svg_(&self, py: Python<'_>) -> PyResult<String> {
        self.graph(py, false)
    }

    /// The model's text (with what was changed), for another process to load.
    #[getter]
    fn text(&self, py: Python<'_>) -> PyResult<String> {
        let session = &self.session().0;
        session
            .model_text()
            .map_err(|d| model_error(py, session, &d))
    }

    /// A sweep: `grid` maps each parameter to its values (a list, or `bgl sweep`'s words:
    /// `"150:300:7"`), every combination run; `summary` as `bgl sweep --summary` takes
    /// it (`["max:E4", "final:Q1"]`; by default the greatest value of every output, or
    /// of every state of a model without outputs).
    /// Runs on all cores here, or, given a Dask `distributed.Client`, as one shard per
    /// worker thread on its workers (each loads the model's text and runs its slice).
    /// Returns a dict of numpy arrays: `run`, the swept parameters, the summaries (NaN
    /// where a run failed), in the order of the runs.
    #[pyo3(signature = (grid, summary = Vec::new(), client = None, jobs = None, stop = None, rtol = None))]
    #[allow(clippy::too_many_arguments)]
    fn sweep<'py>(
        &self,
        py: Python<'py>,
        grid: &Bound<'py, PyDict>,
        summary: Vec<String>,
        client: Option<Bound<'py, PyAny>>,
        jobs: Option<usize>,
        stop: Option<f64>,
        rtol: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut sets = Vec::new();
        for (name, values) in grid.iter() {
            let name: String = name.extract()?;
            let words = match values.extract::<String>() {
                Ok(words) => words,
                Err(_) => {
                    let values: Vec<f64> = values.extract()?;
                    values
                        .iter()
                        .map(|v| format!("{v:?}"))
                        .collect::<Vec<_>>()
                        .join(",")
                }
            };
            sets.push(format!("{name}={words}"));
        }
        let (names, rows) = match client {
            None => self.sweep_shard(py, sets, summary, None, jobs, stop, rtol)?,
            Some(client) => {
                let (text, values) = {
                    let session = &self.session().0;
                    let text = session
                        .model_text()
                        .map_err(|d| model_error(py, session, &d))?;
                    (text, session.set_values().to_vec())
                };
                let values: std::collections::HashMap<String, f64> = values.into_iter().collect();
                py.import("bgl._dask")?
                    .call_method1("sweep", (client, text, values, sets, summary, stop, rtol))?
                    .extract()?
            }
        };
        let table = PyDict::new(py);
        for (j, name) in names.iter().enumerate() {
            let column: Vec<f64> = rows.iter().map(|r| r[j]).collect();
            table.set_item(name, column.into_pyarray(py))?;
        }
        Ok(table)
    }

    /// One shard of a sweep, in the words of `bgl sweep`: `sets` are `NAME=VALUES`
    /// (`v0=150:300:7`, `M=150,180`), `summaries` `STAT:COLUMN`, `shard` `I/N`. Returns
    /// (column names, rows: the run's index, the swept values, the summaries; NaN where a
    /// run failed). The sweep runs on `jobs` threads (all cores by default).
    #[pyo3(signature = (sets, summaries = Vec::new(), shard = None, jobs = None, stop = None, rtol = None))]
    #[allow(clippy::too_many_arguments)]
    fn sweep_shard(
        &self,
        py: Python<'_>,
        sets: Vec<String>,
        summaries: Vec<String>,
        shard: Option<String>,
        jobs: Option<usize>,
        stop: Option<f64>,
        rtol: Option<f64>,
    ) -> PyResult<(Vec<String>, Vec<Vec<f64>>)> {
        let mut guard = self.session();
        let session = &mut guard.0;
        let spec = bgl::study::Spec {
            sets: &sets,
            summaries: &summaries,
            shard: shard.as_deref(),
            ..bgl::study::Spec::default()
        };
        let plan = match session.sweep_plan(&spec) {
            Ok(p) => p,
            Err(d) => return Err(model_error(py, session, &d)),
        };
        let session = &*session;
        let fail = |d: Vec<Diagnostic>| model_error(py, session, &d);
        let mut names = vec!["run".to_string()];
        names.extend(plan.axes.iter().map(|a| a.name.clone()));
        names.extend(plan.wanted.iter().map(|w| w.label.clone()));
        let options = SimulationOptions {
            stop,
            rtol,
            ..SimulationOptions::default()
        };
        let jobs =
            jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let wanted = plan.wanted.len();
        let mut rows = Vec::new();
        session
            .sweep(&plan, &options, jobs, &mut |row| {
                let mut values = vec![row.run as f64];
                values.extend(&row.point);
                match row.outcome {
                    Ok(s) => values.extend(s.values),
                    Err(_) => values.extend(std::iter::repeat_n(f64::NAN, wanted)),
                }
                rows.push(values);
                true
            })
            .map_err(fail)?;
        Ok((names, rows))
    }

    fn __repr__(&self) -> String {
        match self.session().0.analysis() {
            Ok(a) => format!(
                "<bgl.Model {}: {} states, {} parameters>",
                a.model.name,
                a.equations.states.len(),
                a.model.parameters.len()
            ),
            Err(_) => "<bgl.Model>".to_string(),
        }
    }
}

/// A run: `time` and each column by name as numpy arrays.
#[pyclass(module = "bgl")]
struct Run {
    names: Vec<String>,
    width: usize,
    times: Vec<f64>,
    /// Row-major: one row of `width` values per time.
    values: Vec<f64>,
    warnings: String,
    /// For plots: the model's name, the columns' units, and the run's own facts.
    title: String,
    units: std::collections::HashMap<String, String>,
    meta: pipeline::Trajectory,
}

#[pymethods]
impl Run {
    /// The output times.
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.times.clone().into_pyarray(py)
    }

    /// The columns after time: the states, then the outputs.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// What was worth knowing about the run (rendered warnings), or "".
    #[getter]
    fn warnings(&self) -> String {
        self.warnings.clone()
    }

    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if name == "time" {
            return Ok(self.time(py));
        }
        let j = self
            .names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| PyKeyError::new_err(format!("no column {name:?}")))?;
        let column: Vec<f64> = self
            .values
            .iter()
            .skip(j)
            .step_by(self.width)
            .copied()
            .collect();
        Ok(column.into_pyarray(py))
    }

    fn __len__(&self) -> usize {
        self.times.len()
    }

    /// The columns against time as SVG, a panel each; `vars` as `bgl simulate --vars`
    /// takes them (`["E4", "Q4+Q9"]`: `+` shares a panel; patterns such as `"*.q"`).
    #[pyo3(signature = (vars = Vec::new()))]
    fn plot(&self, vars: Vec<String>) -> PyResult<String> {
        let rows = self.values.chunks(self.width.max(1)).map(<[f64]>::to_vec);
        let trajectory = pipeline::Trajectory {
            names: self.names.clone(),
            times: self.times.clone(),
            rows: rows.take(self.times.len()).collect(),
            ..self.meta.clone()
        };
        bgl::report::select_columns(&self.names, &vars)
            .map_err(|d| PyKeyError::new_err(d.message))?;
        let panels = bgl::report::select_panels(&self.names, &vars);
        bgl::report::trajectory_svg(&trajectory, &self.title, &panels, &self.units)
            .map_err(PyException::new_err)
    }

    /// Every column against time, for Jupyter.
    fn _repr_svg_(&self) -> PyResult<String> {
        self.plot(Vec::new())
    }

    /// A pandas DataFrame indexed by time (pandas must be installed).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py.import("pandas")?;
        let data = PyDict::new(py);
        for name in &self.names {
            data.set_item(name, self.__getitem__(py, name)?)?;
        }
        let kwargs = PyDict::new(py);
        kwargs.set_item("index", self.time(py))?;
        let frame = pandas.getattr("DataFrame")?.call((data,), Some(&kwargs))?;
        frame.getattr("index")?.setattr("name", "time")?;
        Ok(frame)
    }

    fn __repr__(&self) -> String {
        format!(
            "<bgl.Run: {} rows of {}>",
            self.times.len(),
            self.names.join(", ")
        )
    }
}

/// `"start"` (or None), `"steady"`, or a time.
fn operating_point(at: Option<&Bound<'_, PyAny>>) -> PyResult<bgl::analysis::OperatingPoint> {
    use bgl::analysis::OperatingPoint;
    let Some(at) = at else {
        return Ok(OperatingPoint::Start);
    };
    if let Ok(t) = at.extract::<f64>() {
        return Ok(OperatingPoint::Time(t));
    }
    match at.extract::<String>()?.as_str() {
        "start" => Ok(OperatingPoint::Start),
        "steady" => Ok(OperatingPoint::Steady),
        other => Err(PyValueError::new_err(format!(
            "at {other:?}: \"start\", \"steady\" or a time"
        ))),
    }
}

#[pymodule]
fn _bgl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<Run>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    Ok(())
}
