//! Exports: the model's equations written for other tools. Each target gets the same
//! facts ([`Facts`]): the states in the model's order, the parameters (free ones tunable,
//! bound ones computed from them), the outputs, the start values and the experiment.
//!
//! - [`c`]: a standalone C model (right-hand side, Jacobian, outputs, events) and a driver;
//! - [`fmu`]: an FMI 2.0 FMU for Model Exchange, the same C compiled into a shared library;
//! - [`matlab`]: MATLAB/Octave functions and an `ode15s` driver script;
//! - [`modelica`]: a flat Modelica model.

pub mod c;
pub mod fmu;
pub mod matlab;
pub mod modelica;

use crate::diagnostics::{code, Diagnostic, Result};
use crate::equations::{naming_of, Style};
use crate::model::SymKind;
use crate::pipeline::{self, Analysis, SimulationOptions};
use crate::solve::Settings;
use crate::symbolic::{simplify, Expr, Sym};

/// The programs an export runs, named by the caller (the core looks nothing up).
#[derive(Clone, Debug)]
pub struct Tools {
    /// The C compiler that builds an FMU's binary.
    pub cc: std::ffi::OsString,
}

impl Default for Tools {
    fn default() -> Tools {
        Tools { cc: "cc".into() }
    }
}

/// Writes the files of an export of `analysis` for `target`: (name, contents).
pub fn files(
    analysis: &Analysis,
    target: Target,
    options: &SimulationOptions,
    tools: &Tools,
) -> Result<Vec<(String, Vec<u8>)>> {
    let facts = Facts::of(analysis, target, options)?;
    let text = |files: Vec<(String, String)>| {
        files
            .into_iter()
            .map(|(name, text)| (name, text.into_bytes()))
            .collect()
    };
    Ok(match target {
        Target::C => text(c::files(&facts)?),
        Target::Fmu(kind) => {
            let fmu = fmu::fmu(&facts, kind)?;
            vec![(
                format!("{}.fmu", fmu.identifier),
                fmu::package(&fmu, &tools.cc)?,
            )]
        }
        Target::Modelica => text(vec![modelica::file(&facts)]),
        Target::Matlab(style) => text(matlab::files(&facts, style)),
    })
}

/// What an export is written for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    C,
    Fmu(fmu::Kind),
    /// MATLAB/Octave, in the model's names or CAMP-G's.
    Matlab(Style),
    Modelica,
}

impl Target {
    pub fn name(self) -> &'static str {
        match self {
            Target::C => "C",
            Target::Fmu(_) => "an FMU",
            Target::Matlab(_) => "MATLAB",
            Target::Modelica => "Modelica",
        }
    }
}

/// A parameter as an export declares it.
#[derive(Clone, Debug)]
pub struct Parameter {
    pub name: String,
    pub sym: Sym,
    /// Its value with every parameter at its default.
    pub value: f64,
    /// Bound to a constant: the user may set it. A bound one follows the free ones.
    pub free: bool,
    /// Its binding in the free parameters alone.
    pub binding: Expr,
    pub doc: Option<String>,
}

/// One named variable of the export: a state or an output.
#[derive(Clone, Debug)]
pub struct Variable {
    pub name: String,
    pub doc: Option<String>,
}

/// Everything a target needs, gathered once.
pub struct Facts<'a> {
    pub analysis: &'a Analysis,
    pub name: String,
    pub states: Vec<Variable>,
    pub parameters: Vec<Parameter>,
    pub outputs: Vec<Variable>,
    /// Start values, in parameters and constants; and at the defaults.
    pub starts: Vec<Expr>,
    pub start_values: Vec<f64>,
    pub experiment: Settings,
    /// What the export was asked with: the parameters' values, the stop time.
    pub options: SimulationOptions,
}

impl<'a> Facts<'a> {
    /// The facts of `analysis`, or why `target` cannot express it.
    /// The parameters' defaults and the experiment are the model's, with `options` on
    /// top (a session's values, the command line's stop time).
    pub fn of(
        analysis: &'a Analysis,
        target: Target,
        options: &SimulationOptions,
    ) -> Result<Facts<'a>> {
        let model = &analysis.model;
        let eqs = &analysis.equations;
        // Modelica is acausal: its tools solve the loops' equations as written; MATLAB's
        // ode15s takes them with a singular mass matrix.
        let takes_daes = matches!(target, Target::Modelica | Target::Matlab(_));
        if !eqs.algebraic.is_empty() && !takes_daes {
            let names: Vec<String> = eqs
                .algebraic
                .iter()
                .map(|a| naming_of(model, &eqs.symbols, Style::Element, a.sym))
                .collect();
            return Err(vec![Diagnostic::error(
                code::CANNOT_EXPORT,
                format!(
                    "this model is a DAE (its algebraic loops leave {} to solve at every \
                     step): {} takes an explicit ODE",
                    crate::diagnostics::listing(&names),
                    target.name()
                ),
            )
            .primary(model.name_span, "a DAE")
            .help(
                "give a resistor or a storage element on the loop a law that can be solved \
                 for its input (see `bgl causality`), export it to Modelica (`--to \
                 modelica`) or MATLAB (`--to matlab`), whose solvers take the loop, or \
                 simulate it with bgl (IDA)",
            )]);
        }
        let values = model
            .constant_values(&options.overrides)
            .map_err(|d| vec![d])?;
        let experiment = pipeline::settings(model, &values, options)?;
        let constant = |s: Sym| match model.symbols.kind(s) {
            SymKind::Constant(c) => Some(Expr::Num(c)),
            _ => None,
        };
        // Each binding in the free parameters: bound ones substituted in order, free ones
        // kept as themselves. A parameter given a value (`--set a=5`) is free with that
        // value, whatever it was bound to, as it is in bgl's own runs.
        let index_of = |s: Sym| model.parameters.iter().position(|p| p.sym == s);
        let free: Vec<bool> = (0..model.parameters.len())
            .map(|k| {
                let mut free = options.overrides.iter().any(|(i, _)| *i == k);
                if !free {
                    free = true;
                    model.parameters[k]
                        .binding
                        .for_each_sym(&mut |s| free &= index_of(s).is_none());
                }
                free
            })
            .collect();
        let mut bindings: Vec<Expr> = model.parameters.iter().map(|p| p.binding.clone()).collect();
        for (k, _) in &options.overrides {
            if let Some(p) = model.parameters.get(*k) {
                bindings[*k] = Expr::Num(values[p.sym.0 as usize]);
            }
        }
        let mut as_free: Vec<Expr> = model.parameters.iter().map(|p| Expr::Sym(p.sym)).collect();
        for &p in &model.parameter_order {
            if free[p] {
                continue;
            }
            let b = model.parameters[p]
                .binding
                .substitute(&|s| constant(s).or_else(|| index_of(s).map(|j| as_free[j].clone())));
            bindings[p] = simplify(&b);
            as_free[p] = bindings[p].clone();
        }
        let parameters = model
            .parameters
            .iter()
            .zip(bindings)
            .zip(free)
            .map(|((p, binding), free)| Parameter {
                name: p.name.clone(),
                sym: p.sym,
                value: values[p.sym.0 as usize],
                free,
                binding,
                doc: p.doc.clone(),
            })
            .collect();
        let states: Vec<Variable> = eqs
            .states
            .iter()
            .map(|s| Variable {
                name: eqs.symbols.name(s.sym).to_string(),
                doc: None,
            })
            .collect();
        let outputs = model
            .outputs
            .iter()
            .map(|o| Variable {
                name: o.name.clone(),
                doc: o.doc.clone(),
            })
            .collect();
        let start_values = eqs.starts.iter().map(|s| s.eval(&values)).collect();
        Ok(Facts {
            analysis,
            name: model.name.clone(),
            states,
            parameters,
            outputs,
            starts: eqs.starts.clone(),
            start_values,
            experiment,
            options: options.clone(),
        })
    }

    /// Each state's scale: its largest magnitude over a run of bgl's at the export's
    /// parameter values (1 where it stays at zero, or where the run fails). An importer
    /// scales its absolute tolerances by these (FMI's nominal values).
    pub fn nominals(&self) -> Vec<f64> {
        let n = self.states.len();
        let mut scale = vec![0.0f64; n];
        if let Ok(run) = pipeline::simulate(self.analysis, &self.options) {
            for row in &run.rows {
                for (s, v) in scale.iter_mut().zip(&row[..n]) {
                    *s = s.max(v.abs());
                }
            }
        }
        scale
            .into_iter()
            .map(|s| if s > 0.0 && s.is_finite() { s } else { 1.0 })
            .collect()
    }

    /// Whether `e` depends on some parameter.
    pub fn uses_parameters(&self, e: &Expr) -> bool {
        let mut any = false;
        e.for_each_sym(&mut |s| any |= self.parameters.iter().any(|p| p.sym == s));
        any
    }

    /// The value of a constant symbol.
    pub fn constant(&self, s: Sym) -> Option<f64> {
        match self.analysis.model.symbols.kind(s) {
            SymKind::Constant(c) => Some(c),
            _ => None,
        }
    }

    /// A DAE's algebraic unknowns at the start, settled on the compiled program with the
    /// export's parameters (zero where they do not settle: the tool starts from there).
    pub fn algebraic_starts(&self) -> Vec<f64> {
        let count = self.analysis.equations.algebraic.len();
        if count == 0 {
            return Vec::new();
        }
        let settled = crate::pipeline::prepare(self.analysis, &self.options)
            .ok()
            .and_then(|mut p| {
                let n = p.program.n;
                let start = p.settings.start;
                crate::solve::settled(&mut p.program, start, &p.y0).map(|y| y[n..].to_vec())
            });
        settled.unwrap_or_else(|| vec![0.0; count])
    }
}

/// An identifier that C, MATLAB and Modelica all accept: `cable.k` is `cable_k`, a leading
/// digit gets an `x`. Distinct names stay distinct where they differed only in such
/// characters by the caller's check ([`unique_identifiers`]).
pub fn identifier(name: &str) -> String {
    let mut id: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !id.starts_with(|c: char| c.is_ascii_alphabetic()) {
        id.insert(0, 'x');
    }
    id
}

/// [`identifier`] of each name, made distinct (and distinct from `reserved`) by a
/// numbered suffix where two would be the same.
pub fn unique_identifiers<'n>(
    names: impl IntoIterator<Item = &'n str>,
    reserved: &[&str],
) -> Vec<String> {
    let mut taken: rustc_hash::FxHashSet<String> = reserved.iter().map(|r| r.to_string()).collect();
    names
        .into_iter()
        .map(|n| {
            let base = identifier(n);
            let mut id = base.clone();
            let mut k = 2;
            while !taken.insert(id.clone()) {
                id = format!("{base}_{k}");
                k += 1;
            }
            id
        })
        .collect()
}
