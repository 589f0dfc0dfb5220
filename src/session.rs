//! The one way in for every front end (the command line, the REPL, the language server,
//! sweeps, exports, Python): a [`Session`] holds the sources, the component libraries
//! (parsed once), the loaded model with what its stages computed, and the parameter
//! values set on it. It does no I/O of its own but reading the files it is handed.

use crate::analysis::{self, Linear, Numeric, OperatingPoint};

use crate::diagnostics::{closest, code, Diagnostic, Result};
use crate::equations::Style;
use crate::library;
use crate::pipeline::{self, Analysis, SimulationOptions, Trajectory};
use crate::source::{FileId, Sources};
use crate::syntax::ast::{self, dotted, Statement};
use crate::syntax::{parse_declarations, parse_file};
use std::path::{Path, PathBuf};

/// A model being worked on.
#[derive(Clone)]
pub struct Session {
    sources: Sources,
    /// The standard library and the folders given, parsed once.
    libraries: Vec<(FileId, ast::File)>,
    model: Option<Loaded>,
    /// Parameter values set on the session, by name: they survive a reload where the
    /// name still exists.
    overrides: Vec<(String, f64)>,
    /// Arguments of the model's instances and elements made parameters (`cart.m`, see
    /// [`Session::expose`]): the model is analysed with them, its text kept as written.
    exposed: Vec<String>,
    /// The model's syntax trees before each change since it was loaded, for
    /// [`Session::undo`].
    history: Vec<ast::File>,
    /// A change that left the model with errors (an element not bonded yet): the tree as
    /// it now stands and its errors; the next change builds on it.
    draft: Option<(ast::File, Vec<Diagnostic>)>,
    /// Models are analysed with the energy audit's outputs (see [`crate::audit`]).
    energy: bool,
    /// The standard library is parsed when a model first uses a component (see
    /// [`Session::with_libraries_on_demand`]).
    standard_pending: bool,
}

#[derive(Clone)]
struct Loaded {
    /// The model file's syntax tree, with what was added and removed since it was loaded.
    tree: ast::File,
    analysis: Analysis,
    /// Compiled at the first run, for every run after it, whatever the parameters.
    compiled: std::cell::OnceCell<pipeline::Compiled>,
    /// The same with the derivatives sensitivities need, compiled at the first such run.
    sensitive: std::cell::OnceCell<pipeline::Compiled>,
}

impl Session {
    /// A session with the standard library.
    pub fn new() -> Session {
        Session::with_libraries(&[])
            .unwrap_or_else(|_| Session::holding(Sources::new(), Vec::new(), false))
    }

    /// A session with the standard library and the `.bgl` files in `folders` (as `--lib`
    /// and `BGL_PATH` name them); a folder that cannot be read, or a library file with
    /// errors, is a diagnostic.
    pub fn with_libraries(folders: &[PathBuf]) -> Result<Session> {
        let mut sources = Sources::new();
        let libraries = library::load(&mut sources, folders)?;
        Ok(Session::holding(sources, libraries, false))
    }

    /// The same, with the standard library parsed only when a model first uses a
    /// component or an import: a one-shot command on a model of plain elements does not
    /// pay for it. What lists the libraries' components (completion) sees it from then on.
    pub fn with_libraries_on_demand(folders: &[PathBuf]) -> Result<Session> {
        let mut sources = Sources::new();
        let libraries = library::load_folders(&mut sources, folders)?;
        Ok(Session::holding(sources, libraries, true))
    }

    fn holding(
        sources: Sources,
        libraries: Vec<(FileId, ast::File)>,
        standard_pending: bool,
    ) -> Session {
        Session {
            sources,
            libraries,
            model: None,
            overrides: Vec::new(),
            exposed: Vec::new(),
            history: Vec::new(),
            draft: None,
            energy: false,
            standard_pending,
        }
    }

    /// Parses the standard library if it waits and `tree` uses components; it comes
    /// before the folders' libraries, as when parsed first.
    fn standard_for(&mut self, tree: &ast::File) {
        if self.standard_pending && library::uses_components(tree) {
            self.standard_pending = false;
            let mut standard = library::load_standard(&mut self.sources);
            standard.append(&mut self.libraries);
            self.libraries = standard;
        }
    }

    /// Analyses models with the energy audit's outputs and state, or without; the loaded
    /// model is analysed again.
    pub fn set_energy_audit(&mut self, on: bool) -> Result<()> {
        if self.energy == on {
            return Ok(());
        }
        self.energy = on;
        let Some(loaded) = &self.model else {
            return Ok(());
        };
        let (tree, file) = (loaded.tree.clone(), loaded.analysis.file);
        self.analyse(tree, file).map(|_| ())
    }

    /// Every source text the session holds: what diagnostics point into.
    pub fn sources(&self) -> &Sources {
        &self.sources
    }

    /// Reads and analyses a model file; a file that cannot be read is a usage error.
    pub fn load_file(&mut self, path: &Path) -> Result<&Analysis> {
        let text = crate::source::read_text(path).map_err(|e| {
            vec![Diagnostic::error(
                code::USAGE,
                format!("cannot read `{}`: {e}", path.display()),
            )
            .help("give the path of a .bgl model file")]
        })?;
        self.load_text(&path.display().to_string(), &text)
    }

    /// Analyses a model given as text, replacing the one loaded before. Parameter values
    /// set earlier stay where the new model has a parameter of that name.
    pub fn load_text(&mut self, name: &str, text: &str) -> Result<&Analysis> {
        self.model = None;
        self.history.clear();
        self.draft = None;
        // The model's text replaces the one before it: the libraries stay.
        let libraries_end = self
            .libraries
            .iter()
            .map(|(f, _)| f.0 as usize + 1)
            .max()
            .unwrap_or(0);
        self.sources.truncate(libraries_end);
        let file = self.sources.add(name, text);
        let tree = parse_file(&self.sources, file)?;
        self.analyse(tree, file)
    }

    /// Analyses `tree` and makes it the loaded model; on errors the session keeps what
    /// it had.
    fn analyse(&mut self, tree: ast::File, file: FileId) -> Result<&Analysis> {
        let analysis = self.analysed(&tree, file)?;
        Ok(self.install(tree, analysis))
    }

    /// The analysis of `tree` as written, with the arguments made parameters (those that
    /// are still arguments of it).
    fn analysed(&mut self, tree: &ast::File, file: FileId) -> Result<Analysis> {
        self.standard_for(tree);
        let tree = if self.exposed.is_empty() {
            std::borrow::Cow::Borrowed(tree)
        } else {
            let mut t = tree.clone();
            crate::elaborate::expose_again(&mut t, &self.exposed, &self.libraries);
            std::borrow::Cow::Owned(t)
        };
        pipeline::analyse_tree_with(&tree, file, &self.libraries, self.energy)
    }

    /// Makes an analysed tree the loaded model.
    fn install(&mut self, tree: ast::File, analysis: Analysis) -> &Analysis {
        self.overrides
            .retain(|(n, _)| analysis.model.parameter(n).is_some());
        self.exposed
            .retain(|n| analysis.model.parameter(n).is_some());
        let loaded = Loaded {
            tree,
            analysis,
            compiled: std::cell::OnceCell::new(),
            sensitive: std::cell::OnceCell::new(),
        };
        &self.model.insert(loaded).analysis
    }

    /// Adds declarations to the loaded model: elements, component instances, junctions,
    /// bonds, parameters, tables, outputs, as in a model file (`R r2(R = 5); bond v ->
    /// r2;`). The model is analysed again with them. When that finds errors (they point
    /// into `text`), the model stays as it was and the change is kept as a draft that the
    /// next change builds on (an element added before its bond), until a change makes it
    /// whole or [`Session::undo`] drops it; text that does not parse changes nothing.
    pub fn add(&mut self, text: &str) -> Result<&Analysis> {
        let (mut tree, file) = self.current()?;
        let added = self
            .sources
            .add(format!("<added {}>", self.sources.len()), text);
        let statements = parse_declarations(&self.sources, added)?;
        if let Some(model) = tree.models.first_mut() {
            model.statements.extend(statements);
        }
        self.change(tree, file)
    }

    /// Removes a declaration from the loaded model: by its name (an element, component
    /// instance, junction, parameter, table or output), with every bond that touches it,
    /// or a bond written as `a -> b`. The model is analysed again without it; when that
    /// finds errors (something else uses it), the model stays as it was and the change
    /// is a draft, as with [`Session::add`].
    pub fn remove(&mut self, what: &str) -> Result<&Analysis> {
        let (mut tree, file) = self.current()?;
        let Some(model) = tree.models.first_mut() else {
            return Err(vec![nothing_named(what, &[])]);
        };
        let removed = match what.split_once("->") {
            Some((from, to)) => remove_bond(&mut model.statements, from.trim(), to.trim()),
            None => remove_named(&mut model.statements, what.trim()),
        };
        if !removed {
            return Err(vec![nothing_named(
                what,
                &declared_names(&model.statements),
            )]);
        }
        self.change(tree, file)
    }

    /// The tree that changes apply to: the draft's, else the loaded model's.
    fn current(&self) -> Result<(ast::File, FileId)> {
        let loaded = self.loaded()?;
        let tree = self.draft.as_ref().map_or(&loaded.tree, |(t, _)| t);
        Ok((tree.clone(), loaded.analysis.file))
    }

    /// The model changed to `tree`, the one before it kept for [`Session::undo`]. A tree
    /// with errors becomes the draft, which later changes build on, and the loaded model
    /// stays as it was.
    fn change(&mut self, tree: ast::File, file: FileId) -> Result<&Analysis> {
        let before = self.loaded()?.tree.clone();
        match self.analysed(&tree, file) {
            Ok(analysis) => {
                self.draft = None;
                self.history.push(before);
                Ok(self.install(tree, analysis))
            }
            Err(errors) => {
                self.draft = Some((tree, errors.clone()));
                Err(errors)
            }
        }
    }

    /// The errors of the changes made since the model last analysed (`None` when there
    /// is no such draft): what the model as it now stands still lacks.
    pub fn draft_errors(&self) -> Option<&[Diagnostic]> {
        self.draft.as_ref().map(|(_, e)| e.as_slice())
    }

    /// Takes back the draft (changes that left errors), else the last addition or
    /// removal since the model was loaded.
    pub fn undo(&mut self) -> Result<&Analysis> {
        if self.draft.take().is_some() {
            return self.analysis();
        }
        let file = self.loaded()?.analysis.file;
        let Some(tree) = self.history.pop() else {
            return Err(vec![Diagnostic::error(code::USAGE, "nothing to undo")
                .help(
                    "additions and removals since the model was loaded can be undone",
                )]);
        };
        self.analyse(tree, file)
    }

    /// The loaded model as it now stands, as the text of a `.bgl` file (its components
    /// first) that loads again to the same equations: the values given by
    /// [`Session::set`] are written as the parameters' bindings.
    pub fn model_text(&self) -> Result<String> {
        let mut tree = self.loaded()?.tree.clone();
        if let Some(model) = tree.models.first_mut() {
            for st in &mut model.statements {
                let ast::Statement::Parameters(ps) = st else {
                    continue;
                };
                for p in ps {
                    let set = self.overrides.iter().find(|(n, _)| *n == p.name.name);
                    if let (Some((_, v)), Some(e)) = (set, &mut p.value) {
                        e.kind = ast::ExprKind::Number(*v);
                    }
                }
            }
            // An argument made a parameter and set is written as the argument.
            for (n, v) in &self.overrides {
                if self.exposed.contains(n) {
                    crate::elaborate::write_argument(model, n, *v);
                }
            }
        }
        let mut text = String::new();
        for (name, component) in &tree.components {
            // Packages were unfolded: a component in one is written under its full name.
            let mut c = component.clone();
            c.name.name = name.clone();
            text.push_str(&crate::syntax::print::model_text(&c, "component"));
        }
        for model in &tree.models {
            text.push_str(&crate::syntax::print::model_text(model, "model"));
        }
        Ok(text)
    }

    /// Parses an expression typed by the user (errors point into it).
    pub fn parse_expression(&mut self, text: &str) -> Result<ast::Expr> {
        let typed = self
            .sources
            .add(format!("<typed {}>", self.sources.len()), text);
        crate::syntax::parse_expr(&self.sources, typed)
    }

    /// The names a user may type about the loaded model: its elements, junctions,
    /// parameters, tables and outputs, the run's columns, and the libraries' components.
    pub fn names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .libraries
            .iter()
            .flat_map(|(_, f)| f.components.iter().map(|(n, _)| n.clone()))
            .collect();
        if let Ok(loaded) = self.loaded() {
            if let Some(model) = loaded.tree.models.first() {
                names.extend(
                    declared_names(&model.statements)
                        .into_iter()
                        .filter(|n| !n.contains(" -> ")),
                );
            }
            names.extend(pipeline::column_names(&loaded.analysis));
        }
        names
    }

    /// The loaded model, analysed.
    pub fn analysis(&self) -> Result<&Analysis> {
        self.loaded().map(|m| &m.analysis)
    }

    fn loaded(&self) -> Result<&Loaded> {
        self.model.as_ref().ok_or_else(no_model)
    }

    /// Sets a parameter for the runs and analyses that follow; an unknown name is a
    /// usage error that suggests the closest.
    pub fn set(&mut self, name: &str, value: f64) -> std::result::Result<(), Diagnostic> {
        self.expose(&[name])?;
        let a = self.analysis().map_err(|mut d| d.remove(0))?;
        self.parameter_index(a, name)?;
        if !value.is_finite() {
            return Err(Diagnostic::error(
                code::USAGE,
                format!("`{name}` cannot be {value}: a parameter's value is a finite number"),
            )
            .help("give a value between -1.8e308 and 1.8e308, the range of a double"));
        }
        match self.overrides.iter_mut().find(|(n, _)| n == name) {
            Some((_, v)) => *v = value,
            None => self.overrides.push((name.to_string(), value)),
        }
        Ok(())
    }

    /// Makes each of `names` that is an argument of the model's own instances or elements
    /// (`cart.m` of `Mass cart(m = 2)`, `spring.C` of `C spring(C = 1/k)`) a parameter of
    /// the model, bound to the argument's value, so that it can be set, swept and fitted
    /// without compiling per value; the model is analysed again once. Other names are
    /// left for the parameter lookup to report. An argument that is not a parameter's
    /// value (one that reads `time` or a state) is an error.
    pub fn expose(&mut self, names: &[&str]) -> std::result::Result<(), Diagnostic> {
        let a = self.analysis().map_err(|mut d| d.remove(0))?;
        let new: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| n.contains('.') && a.model.parameter(n).is_none())
            .collect();
        if new.is_empty() {
            return Ok(());
        }
        let file = a.file;
        let loaded = self.loaded().map_err(|mut d| d.remove(0))?;
        let mut tree = loaded.tree.clone();
        crate::elaborate::expose_again(&mut tree, &self.exposed, &self.libraries);
        crate::elaborate::expose(&mut tree, &new, &self.libraries)?;
        let analysis = pipeline::analyse_tree_with(&tree, file, &self.libraries, self.energy)
            .map_err(|mut d| d.remove(0))?;
        let made: Vec<String> = new
            .iter()
            .filter(|n| analysis.model.parameter(n).is_some())
            .map(|n| n.to_string())
            .collect();
        if made.is_empty() {
            return Ok(());
        }
        self.exposed.extend(made);
        // The model as written stays; what was computed from it is computed again.
        if let Some(loaded) = &mut self.model {
            *loaded = Loaded {
                tree: std::mem::take(&mut loaded.tree),
                analysis,
                compiled: std::cell::OnceCell::new(),
                sensitive: std::cell::OnceCell::new(),
            };
        }
        Ok(())
    }

    /// Each state's rate, `der(x)`, at `time` with the states at `states` (in the order of
    /// [`Session::columns`]) and the parameters as they now stand: what the model's
    /// equations give there. A DAE's algebraic unknowns (which a run's columns do not
    /// hold) are settled at those states first, from zero as a run starts; every rate is
    /// NaN where they do not settle.
    pub fn rates(&self, time: f64, states: &[f64]) -> Result<Vec<f64>> {
        let a = self.analysis()?;
        let eqs = &a.equations;
        if !eqs.algebraic.is_empty() {
            let pipeline::Prepared {
                mut program, order, ..
            } = self.prepare(&SimulationOptions::default())?;
            let x: Vec<f64> = order
                .iter()
                .map(|&k| states.get(k).copied().unwrap_or(f64::NAN))
                .collect();
            let mut rates = vec![f64::NAN; order.len()];
            if let Some(solved) = crate::solve::rates_at(&mut program, time, &x) {
                for (k, &model) in order.iter().enumerate() {
                    rates[model] = solved[k];
                }
            }
            return Ok(rates);
        }
        let values = self.values_at(a, time, states)?;
        Ok(eqs.rhs_full.iter().map(|e| e.eval(&values)).collect())
    }

    /// Every symbol's value for `a` at `time` with the states at `states`: the parameters
    /// as they now stand, the states, the time; NaN for the rest.
    fn values_at(&self, a: &Analysis, time: f64, states: &[f64]) -> Result<Vec<f64>> {
        let eqs = &a.equations;
        let mut values = a
            .model
            .constant_values(&self.overrides_by_index(a))
            .map_err(|d| vec![d])?;
        values.resize(eqs.symbols.len(), f64::NAN);
        for (s, x) in eqs.states.iter().zip(states) {
            values[s.sym.0 as usize] = *x;
        }
        for (i, v) in values.iter_mut().enumerate() {
            if eqs.symbols.kind(crate::symbolic::Sym(i as u32)) == crate::model::SymKind::Time {
                *v = time;
            }
        }
        Ok(values)
    }

    /// The value of `expr`, typed about the loaded model and reading any of its
    /// variables (`c.capacitor.e`, `r.a.f`, `bond[3].f`, `j.e`), at `time` with the
    /// states at `states` (in the order of [`Session::columns`]): the model is analysed
    /// again with `expr` as one more output, and that output's equation evaluated there.
    /// The loaded model is not changed. NaN where `expr` reads a DAE's algebraic
    /// unknowns, which a run's columns do not hold.
    pub fn value_at(&mut self, expr: &ast::Expr, time: f64, states: &[f64]) -> Result<f64> {
        const TYPED: &str = "_bgl_typed_value";
        let loaded = self.loaded()?;
        let (mut tree, file) = (loaded.tree.clone(), loaded.analysis.file);
        let Some(model) = tree.models.first_mut() else {
            return Err(no_model());
        };
        let name = ast::Ident {
            name: TYPED.to_string(),
            span: expr.span,
        };
        model
            .statements
            .push(ast::Statement::Output(ast::OutputDecl {
                name,
                unit: None,
                value: expr.clone(),
                doc: None,
            }));
        let a = self.analysed(&tree, file)?;
        let Some(k) = a.model.outputs.iter().position(|o| o.name == TYPED) else {
            return Ok(f64::NAN);
        };
        let values = self.values_at(&a, time, states)?;
        Ok(a.equations.outputs[k].eval(&values))
    }

    /// Every parameter's value as it now stands, in declaration order.
    pub fn parameters(&self) -> Result<Vec<(String, f64)>> {
        let a = self.analysis()?;
        let values = a
            .model
            .constant_values(&self.overrides_by_index(a))
            .map_err(|d| vec![d])?;
        Ok(a.model
            .parameters
            .iter()
            .map(|p| (p.name.clone(), values[p.sym.0 as usize]))
            .collect())
    }

    fn overrides_by_index(&self, a: &Analysis) -> Vec<(usize, f64)> {
        self.overrides
            .iter()
            .filter_map(|(n, v)| a.model.parameter(n).map(|i| (i, *v)))
            .collect()
    }

    /// The parameter values set on the session (`set`), in the order set: what another
    /// process needs beside the model's text to run the same model.
    pub fn set_values(&self) -> &[(String, f64)] {
        &self.overrides
    }

    /// The model's numeric program, compiled once: a parameter change does not compile
    /// again.
    pub fn compiled(&self) -> Result<&pipeline::Compiled> {
        let loaded = self.loaded()?;
        if let Some(c) = loaded.compiled.get() {
            return Ok(c);
        }
        let compiled = pipeline::compile(&loaded.analysis)?;
        Ok(loaded.compiled.get_or_init(|| compiled))
    }

    /// Simulates the model with the session's parameter values (those in `options` come
    /// on top of them).
    pub fn simulate(&self, options: &SimulationOptions) -> Result<Trajectory> {
        let a = self.analysis()?;
        pipeline::simulate_compiled(a, self.compiled()?, &self.with_overrides(a, options))
    }

    /// The same, handing each row to `sink` as it is computed instead of keeping it (see
    /// [`pipeline::simulate_with`]); the columns are [`Session::columns`].
    pub fn simulate_with(
        &self,
        options: &SimulationOptions,
        sink: &mut dyn FnMut(f64, &[f64]) -> bool,
    ) -> Result<Trajectory> {
        let a = self.analysis()?;
        pipeline::simulate_with(a, self.compiled()?, &self.with_overrides(a, options), sink)
    }

    /// The files of an export of the model for `target` (see [`crate::export`]), with
    /// the session's parameter values as the defaults and `options` on top.
    pub fn export(
        &self,
        target: crate::export::Target,
        options: &SimulationOptions,
        tools: &crate::export::Tools,
    ) -> Result<Vec<(String, Vec<u8>)>> {
        let a = self.analysis()?;
        crate::export::files(a, target, &self.with_overrides(a, options), tools)
    }

    /// A run made ready with the session's parameter values (and `options` on top), to
    /// integrate on any thread with [`pipeline::run_prepared`] and explain with
    /// [`Session::conclude`]: a front end that must not hold a lock while the solver
    /// runs (Python's) splits a run so.
    pub fn prepare(&self, options: &SimulationOptions) -> Result<pipeline::Prepared> {
        let a = self.analysis()?;
        pipeline::instantiate(a, self.compiled()?, &self.with_overrides(a, options))
    }

    /// A prepared run's result in the model's terms (see [`Session::prepare`]).
    pub fn conclude(&self, options: &SimulationOptions, ran: pipeline::Ran) -> Result<Trajectory> {
        let a = self.analysis()?;
        pipeline::conclude(a, &self.with_overrides(a, options), ran)
    }

    /// A sweep's plan from its words (see [`crate::study::Plan::new`]).
    pub fn sweep_plan(&mut self, spec: &crate::study::Spec) -> Result<crate::study::Plan> {
        let names: Vec<&str> = spec
            .sets
            .iter()
            .chain(spec.samples)
            .filter_map(|s| s.split_once('=').map(|(n, _)| n.trim()))
            .collect();
        self.expose(&names).map_err(|d| vec![d])?;
        crate::study::Plan::new(self.analysis()?, spec).map_err(|d| vec![d])
    }

    /// Runs a sweep on `jobs` threads with the session's parameter values under the swept
    /// ones, one compilation for every run, handing each row to `out` in the plan's order
    /// (see [`crate::study::sweep`]).
    pub fn sweep(
        &self,
        plan: &crate::study::Plan,
        options: &SimulationOptions,
        jobs: usize,
        out: &mut dyn FnMut(crate::study::SweepRow) -> bool,
    ) -> Result<()> {
        let a = self.analysis()?;
        let options = self.with_overrides(a, options);
        crate::study::sweep(a, self.compiled()?, &options, plan, jobs, out).map_err(|d| vec![d])
    }

    /// A run with the sensitivities of every state and output to the parameters named
    /// (see [`crate::study::sensitivities`]), with the session's parameter values and
    /// `options` on top; an unknown name is a usage error that suggests the closest.
    pub fn sensitivities(
        &self,
        options: &SimulationOptions,
        parameters: &[&str],
    ) -> Result<crate::study::Sensitivities> {
        let a = self.analysis()?;
        let indices = parameters
            .iter()
            .map(|name| self.parameter_index(a, name))
            .collect::<std::result::Result<Vec<usize>, Diagnostic>>()
            .map_err(|d| vec![d])?;
        // One parameter named twice would give each of its columns twice.
        for (k, name) in parameters.iter().enumerate() {
            if parameters[..k].contains(name) {
                return Err(vec![Diagnostic::error(
                    code::USAGE,
                    format!("`{name}` is named twice"),
                )
                .help("name each parameter once")]);
            }
        }
        let loaded = self.loaded()?;
        let compiled = match loaded.sensitive.get() {
            Some(c) => c,
            None => {
                let c = pipeline::compile_for_sensitivity(a)?;
                loaded.sensitive.get_or_init(|| c)
            }
        };
        crate::study::sensitivities(a, compiled, &self.with_overrides(a, options), &indices)
    }

    /// Fits the unknown parameters to the measurements (see [`crate::study::fit`]), the
    /// others at the session's values and `options`' on top.
    pub fn fit(
        &self,
        options: &SimulationOptions,
        data: &crate::study::Measurements,
        unknowns: &[crate::study::Unknown],
    ) -> Result<crate::study::Fit> {
        let a = self.analysis()?;
        let indices = unknowns
            .iter()
            .map(|u| self.parameter_index(a, &u.name))
            .collect::<std::result::Result<Vec<usize>, Diagnostic>>()
            .map_err(|d| vec![d])?;
        let names: Vec<&str> = unknowns.iter().map(|u| u.name.as_str()).collect();
        let mut options = self.with_overrides(a, options);
        options.times = Some(data.times.clone());
        let values = a
            .model
            .constant_values(&options.overrides)
            .map_err(|d| vec![d])?;
        let settings = pipeline::settings(&a.model, &values, &options)?;
        crate::study::fit(data, unknowns, settings.start, |p, tighter| {
            let mut trial = options.clone();
            trial
                .overrides
                .extend(indices.iter().copied().zip(p.iter().copied()));
            if tighter != 1.0 {
                trial.rtol = Some((settings.rtol * tighter).max(pipeline::MIN_RTOL));
            }
            self.sensitivities(&trial, &names)
        })
    }

    /// The component libraries, parsed: the standard library's files and those of the
    /// folders given.
    pub fn libraries(&self) -> &[(FileId, ast::File)] {
        &self.libraries
    }

    /// A parameter's index in the loaded model, or a usage error that suggests the
    /// closest name.
    pub fn parameter(&mut self, name: &str) -> std::result::Result<usize, Diagnostic> {
        self.expose(&[name])?;
        let a = self.analysis().map_err(|mut d| d.remove(0))?;
        self.parameter_index(a, name)
    }

    fn parameter_index(&self, a: &Analysis, name: &str) -> std::result::Result<usize, Diagnostic> {
        a.model
            .parameter(name)
            .ok_or_else(|| a.model.not_a_parameter(name))
    }

    /// The columns of a run after `time`: every state, then every output.
    pub fn columns(&self) -> Result<Vec<String>> {
        Ok(pipeline::column_names(self.analysis()?))
    }

    /// `options` with the session's parameter values under its own.
    fn with_overrides(&self, a: &Analysis, options: &SimulationOptions) -> SimulationOptions {
        let mut options = options.clone();
        let mut overrides = self.overrides_by_index(a);
        // Later ones win: those of `options` over the session's.
        overrides.extend(options.overrides.iter().copied());
        overrides.reverse();
        let mut seen = Vec::new();
        overrides.retain(|(i, _)| {
            let first = !seen.contains(i);
            seen.push(*i);
            first
        });
        options.overrides = overrides;
        options
    }

    /// The state equations as text, in the style asked for.
    pub fn equations_text(&self, style: Style) -> Result<String> {
        Ok(crate::report::equations_text(self.analysis()?, style))
    }

    /// The state equations as JSON, with every parameter's value as it now stands.
    pub fn equations_json(&self, style: Style) -> Result<serde_json::Value> {
        let a = self.analysis()?;
        let values = a
            .model
            .constant_values(&self.overrides_by_index(a))
            .map_err(|d| vec![d])?;
        Ok(crate::report::equations_json(a, style, &values))
    }

    /// The linear model (symbolic) and its matrices at an operating point. The
    /// matrices are not checked: [`analysis::finite`] checks the part a use needs.
    pub fn linearise(&self, at: &OperatingPoint, style: Style) -> Result<(Linear, Numeric)> {
        let a = self.analysis()?;
        let lin = analysis::linearize(a, style)?;
        let values = analysis::operating_point(a, &self.overrides_by_index(a), at)?;
        let num = lin.numeric(&values);
        Ok((lin, num))
    }
}

/// Removes the bond from `from` to `to` (ends as written); whether there was one.
fn remove_bond(statements: &mut Vec<Statement>, from: &str, to: &str) -> bool {
    let before = statements.len();
    statements.retain(
        |s| !matches!(s, Statement::Bond(b) if dotted(&b.from) == from && dotted(&b.to) == to),
    );
    statements.len() < before
}

/// Removes the declaration of `name` and every bond to or from it; whether there was one.
fn remove_named(statements: &mut Vec<Statement>, name: &str) -> bool {
    let mut removed = false;
    let is = |i: &ast::Ident| i.name == name;
    statements.retain_mut(|s| {
        let keep = match s {
            Statement::Element(e) => !is(&e.name),
            Statement::Table(t) => !is(&t.name),
            Statement::Output(o) => !is(&o.name),
            Statement::Parameters(ps) => {
                ps.retain(|p| !is(&p.name));
                !ps.is_empty()
            }
            Statement::Junctions(j) => {
                let had = j.names.len();
                j.names.retain(|n| !is(n));
                removed |= j.names.len() < had;
                !j.names.is_empty()
            }
            _ => true,
        };
        removed |= !keep;
        keep
    });
    // Its bonds go too (and only when it was there: a bond is not a declaration).
    if removed {
        statements.retain(|s| match s {
            Statement::Bond(b) => ![&b.from, &b.to]
                .iter()
                .any(|end| end.first().is_some_and(is)),
            _ => true,
        });
    }
    removed
}

/// The names `remove` can take.
fn declared_names(statements: &[Statement]) -> Vec<String> {
    let mut names = Vec::new();
    for s in statements {
        match s {
            Statement::Element(e) => names.push(e.name.name.clone()),
            Statement::Table(t) => names.push(t.name.name.clone()),
            Statement::Output(o) => names.push(o.name.name.clone()),
            Statement::Parameters(ps) => names.extend(ps.iter().map(|p| p.name.name.clone())),
            Statement::Junctions(j) => names.extend(j.names.iter().map(|n| n.name.clone())),
            Statement::Bond(b) => names.push(format!("{} -> {}", dotted(&b.from), dotted(&b.to))),
            _ => {}
        }
    }
    names
}

fn nothing_named(what: &str, names: &[String]) -> Diagnostic {
    let hint = match closest(what.trim(), names.iter().map(String::as_str)) {
        Some(c) => format!("did you mean `{c}`?"),
        None => "give the name of an element, junction, parameter, table or output, or a bond as `a -> b`".to_string(),
    };
    Diagnostic::error(
        code::USAGE,
        format!("the model declares nothing called `{}`", what.trim()),
    )
    .help(hint)
}

impl Default for Session {
    fn default() -> Session {
        Session::new()
    }
}

/// What a session without a loaded model answers.
fn no_model() -> Vec<Diagnostic> {
    vec![Diagnostic::error(code::USAGE, "no model is loaded").help("load a model file first")]
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: &str = "model Decay
      parameter Real R = 2;  parameter Real C0 = 0.5;
      C c(C = C0, q0 = 1);  R r(R = R);  0 n;
      bond n -> c;  bond n -> r;
      experiment(stop = 1, interval = 0.5);
    end Decay;";

    /// On demand, the standard library is parsed for the first model that uses it, and
    /// models of plain elements never parse it.
    #[test]
    fn the_standard_library_is_parsed_when_a_model_first_uses_it() {
        let stdlib = |s: &Session| {
            s.sources()
                .files()
                .filter(|f| f.name.starts_with("stdlib/"))
                .count()
        };
        let mut s = Session::with_libraries_on_demand(&[]).expect("a session");
        s.load_text("decay.bgl", MODEL).expect("loads");
        assert_eq!(stdlib(&s), 0);
        assert!(!s.names().iter().any(|n| n == "Mechanical.Mass"));
        let mistyped = "model M import Mechanical.*; Mas cart(m = 1); end M;";
        let errors = s
            .load_text("m.bgl", mistyped)
            .expect_err("an unknown component");
        assert!(
            errors[0]
                .help
                .as_deref()
                .is_some_and(|h| h.contains("Mass")),
            "{errors:?}"
        );
        assert_eq!(stdlib(&s), crate::library::STANDARD.len());
        let parts = "model M import Mechanical.*; Mass cart(m = 1); Force push(F = 1); bond push.a -> cart.a; end M;";
        s.load_text("m.bgl", parts).expect("loads");
        assert!(s.names().iter().any(|n| n == "Mechanical.Mass"));
        s.load_text("decay.bgl", MODEL).expect("loads again");
        let files = s.sources().len();
        s.load_text("decay.bgl", MODEL).expect("and again");
        assert_eq!(s.sources().len(), files, "the sources do not grow");
        assert_eq!(stdlib(&s), crate::library::STANDARD.len());
    }

    /// q = exp(−t/(R C0)) at t = 1.
    fn final_charge(session: &Session) -> f64 {
        let t = session
            .simulate(&SimulationOptions {
                rtol: Some(1e-10),
                atol: Some(1e-12),
                ..SimulationOptions::default()
            })
            .expect("a run");
        *t.column("c.q").expect("q").last().expect("rows")
    }

    #[test]
    fn a_parameter_change_runs_the_same_compiled_program() {
        let mut s = Session::new();
        s.load_text("decay.bgl", MODEL).expect("loads");
        assert!((final_charge(&s) - (-1.0f64).exp()).abs() < 1e-8);
        let before: *const pipeline::Compiled = s.compiled().expect("compiled");
        s.set("R", 4.0).expect("R");
        assert!((final_charge(&s) - (-0.5f64).exp()).abs() < 1e-8);
        // A parameter others depend on: C0 = 0.25 gives R C0 = 1 again.
        s.set("C0", 0.25).expect("C0");
        assert!((final_charge(&s) - (-1.0f64).exp()).abs() < 1e-8);
        let after: *const pipeline::Compiled = s.compiled().expect("compiled");
        assert_eq!(before, after, "no new compilation");
        let values = s.parameters().expect("values");
        assert_eq!(values, [("R".to_string(), 4.0), ("C0".to_string(), 0.25)]);
    }

    #[test]
    fn parameters_survive_a_reload_where_their_names_do() {
        let mut s = Session::new();
        s.load_text("decay.bgl", MODEL).expect("loads");
        s.set("R", 4.0).expect("R");
        s.load_text("decay.bgl", MODEL).expect("loads again");
        assert_eq!(s.parameters().expect("values")[0], ("R".to_string(), 4.0));
        let renamed = MODEL
            .replace("R = R", "R = Rr")
            .replace("Real R =", "Real Rr =");
        s.load_text("decay.bgl", &renamed).expect("loads");
        assert_eq!(s.parameters().expect("values")[0], ("Rr".to_string(), 2.0));
        // Sources do not grow with each reload: the libraries and one model.
        let files = s.sources().len();
        s.load_text("decay.bgl", MODEL).expect("loads");
        assert_eq!(s.sources().len(), files);
    }

    /// Declarations added and removed: a second resistor in parallel halves the time
    /// constant (q = exp(−t/(R‖R2 · C0)) = exp(−2) at t = 1), removing it restores it,
    /// and removing the resistor leaves the charge where it started.
    #[test]
    fn declarations_can_be_added_and_removed() {
        let mut s = Session::new();
        s.load_text("decay.bgl", MODEL).expect("loads");
        s.add("R r2(R = 2);  bond n -> r2;").expect("adds");
        assert!((final_charge(&s) - (-2.0f64).exp()).abs() < 1e-8);
        s.remove("r2").expect("removes");
        assert!((final_charge(&s) - (-1.0f64).exp()).abs() < 1e-8);
        // A bond removed with its far element: the resistor gone, the junction is left
        // with one bond and the resistor with none; the model stays as it was.
        let errors = s.remove("n -> r").expect_err("a dangling resistor");
        assert_eq!(errors[0].code, "E0303", "{errors:?}");
        assert!(s.draft_errors().is_some());
        assert!((final_charge(&s) - (-1.0f64).exp()).abs() < 1e-8);
        // The draft dropped, changes apply to the model again.
        s.undo().expect("the draft goes");
        assert!(s.draft_errors().is_none());
        s.add("I l(I = 0.02); bond n -> l;").expect("adds");
        s.remove("r").expect("removes the element and its bond");
        // C and I alone: q = cos(ωt), ω = 1/√(I·C0) = 10 (1e-6: the run's rtol 1e-10 over
        // ten radians, with margin).
        let q = final_charge(&s);
        assert!((q - 10f64.cos()).abs() < 1e-6, "{q}");
    }

    #[test]
    fn a_bad_addition_leaves_the_model_as_it_was() {
        let mut s = Session::new();
        s.load_text("decay.bgl", MODEL).expect("loads");
        let errors = s.add("bond n -> nowhere;").expect_err("no such element");
        assert_eq!(errors[0].code, "E0301");
        let span = errors[0].labels[0].span;
        assert!(s.sources().get(span.file).name.starts_with("<added"));
        assert!((final_charge(&s) - (-1.0f64).exp()).abs() < 1e-8);
        // Kept as a draft that a later change can complete: declaring the end does.
        s.add("R nowhere(R = 1);").expect("the draft is whole");
        assert!(s.draft_errors().is_none());
        s.undo().expect("back to the model as loaded");
        assert!((final_charge(&s) - (-1.0f64).exp()).abs() < 1e-8);
        let errors = s.add("R r2(R = ;").expect_err("a syntax error");
        assert!(!errors.is_empty());
        let d = s.remove("rr").expect_err("no such name");
        assert_eq!(d[0].help.as_deref(), Some("did you mean `r`?"));
        assert!(s.remove("").is_err());
        assert!(s.remove(" -> ").is_err());
        assert!(s.add("model M end M;").is_err());
        assert!(s.add("").is_ok(), "nothing added is no change");
        // Removing what others use is refused: `R` is the resistor's value.
        assert!(s.remove("R").is_err());
        assert_eq!(s.parameters().expect("values").len(), 2);
    }

    #[test]
    fn mistakes_are_diagnostics() {
        let mut s = Session::new();
        assert_eq!(
            s.simulate(&SimulationOptions::default())
                .expect_err("no model")[0]
                .code,
            code::USAGE
        );
        s.load_text("decay.bgl", MODEL).expect("loads");
        let d = s.set("RR", 1.0).expect_err("unknown");
        assert!(d.help.as_deref().unwrap_or("").contains("`R`"), "{d:?}");
        assert!(s.set("R", f64::NAN).is_err());
        assert!(s.load_file(Path::new("/nonexistent.bgl")).is_err());
    }
}
