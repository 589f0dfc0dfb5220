//! The REPL's language, apart from the terminal: each line typed is a command (`:sim 2`),
//! declarations that change the loaded model (`R leak(R = 1e4);`), or an expression to
//! evaluate (`k/m`). [`Repl::line`] answers one line with the text to show, so that the
//! terminal front end (`bgl repl`), scripts and tests drive the same thing. An error never
//! ends the session: it is a diagnostic with its span in what was typed.

mod evaluate;

use crate::analysis::{self, Needs, OperatingPoint};
use crate::diagnostics::{category, closest, code, render, Category, Diagnostic};
use crate::equations::Style;
use crate::pipeline::{SimulationOptions, Trajectory};
use crate::report;
use crate::Session;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The commands, with their arguments and what they do: `:help` prints this, and
/// completion offers the names.
pub const COMMANDS: &[(&str, &str, &str)] = &[
    (":load", "FILE", "load a model file"),
    (
        ":reload",
        "",
        "load the file again, keeping parameter values whose names remain",
    ),
    (
        ":check",
        "",
        "one line on the model: elements, bonds, states",
    ),
    (":eq", "[campg]", "the state equations"),
    (
        ":causality",
        "",
        "every bond's causal stroke, and the loops",
    ),
    (":params", "", "every parameter and its value"),
    (":set", "NAME = VALUE", "set a parameter for what follows"),
    (":sim", "[STOP]", "simulate (to STOP), and keep the run"),
    (
        ":show",
        "[VAR…]",
        "final, minimum and maximum of the last run's columns",
    ),
    (
        ":plot",
        "[VAR…] [to FILE.svg]",
        "the last run's columns against time, here or to an SVG file",
    ),
    (
        ":graph",
        "[to FILE.svg|FILE.dot]",
        "the bond graph with its causal strokes: DOT here, or drawn to an SVG file",
    ),
    (":linear", "", "the A, B, C, D matrices at the start"),
    (":tf", "INPUT OUTPUT", "the transfer function between them"),
    (":modes", "", "eigenvalues, frequencies and damping"),
    (
        ":del",
        "NAME | A -> B",
        "remove a declaration (with its bonds), or a bond",
    ),
    (":undo", "", "take back the last change to the model"),
    (
        ":save",
        "FILE",
        "write the model as it now stands, `:set` values included, to a .bgl file",
    ),
    (":help", "[COMMAND]", "this list, or one command"),
    (":quit", "", "leave (so does Ctrl-D)"),
];

/// Said when a command needs the whole model and the changes since it last analysed
/// left errors.
const DRAFT: &str =
    "the model is not complete since the last change: go on changing it, or `:undo`\n";

/// What a line gave: the text to show, and whether the session ends.
#[derive(Debug, Default, PartialEq)]
pub struct Reply {
    pub text: String,
    pub quit: bool,
}

impl Reply {
    fn text(text: impl Into<String>) -> Reply {
        Reply {
            text: text.into(),
            quit: false,
        }
    }
}

/// A REPL session: the model session, the file it came from, the last run, and a
/// declaration still being typed.
pub struct Repl {
    session: Session,
    file: Option<PathBuf>,
    last_run: Option<Trajectory>,
    /// Lines of a declaration that is not complete yet (no `;` at its end), of an
    /// expression (a bracket open, or an operator last), or of a model being typed.
    pending: String,
    unfinished: Unfinished,
    /// Colours in diagnostics (a terminal).
    pub color: bool,
    /// Set (by Ctrl-C) to stop the run under way.
    pub cancel: Arc<AtomicBool>,
    /// The worst error any reply gave so far: a script's exit code.
    failure: std::cell::Cell<Option<Category>>,
}

/// What the lines typed so far make, once complete.
#[derive(Clone, Debug, PartialEq)]
enum Unfinished {
    Declaration,
    Expression,
    /// A whole model, `model Name` … `end Name;`, as OMShell takes a class typed at its
    /// prompt: it replaces the one loaded.
    Model(String),
}

/// The columns of `run` that `items` choose, checked already.
fn columns(run: &Trajectory, items: &[String]) -> Vec<usize> {
    report::select_columns(&run.names, items).unwrap_or_default()
}

impl Repl {
    pub fn new(session: Session) -> Repl {
        Repl {
            session,
            file: None,
            last_run: None,
            pending: String::new(),
            unfinished: Unfinished::Declaration,
            color: false,
            cancel: Arc::new(AtomicBool::new(false)),
            failure: std::cell::Cell::new(None),
        }
    }

    /// The worst error a reply has given (a model error over a usage error), if any.
    pub fn failure(&self) -> Option<Category> {
        self.failure.get()
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The prompt: `bgl> `, or `...> ` while a declaration or an expression continues.
    pub fn prompt(&self) -> &'static str {
        if self.pending.is_empty() {
            "bgl> "
        } else {
            "...> "
        }
    }

    /// Drops a declaration still being typed (Ctrl-C at the prompt); whether there was one.
    pub fn clear_pending(&mut self) -> bool {
        !std::mem::take(&mut self.pending).is_empty()
    }

    /// Ends the input: a declaration or an expression still unfinished is answered as it
    /// stands, so its error says what is missing rather than nothing being said.
    pub fn finish(&mut self) -> Reply {
        if self.pending.is_empty() {
            return Reply::default();
        }
        let text = std::mem::take(&mut self.pending);
        match self.unfinished {
            Unfinished::Expression => self.expression(text.trim()),
            Unfinished::Declaration => self.declarations(&text),
            Unfinished::Model(_) => self.typed_model(&text),
        }
    }

    /// Answers one line.
    pub fn line(&mut self, line: &str) -> Reply {
        // A command ends an unfinished declaration, which is dropped.
        if !self.pending.is_empty() && line.trim_start().starts_with(':') {
            self.pending.clear();
            let what = match self.unfinished {
                Unfinished::Expression => "expression",
                Unfinished::Declaration => "declaration",
                Unfinished::Model(_) => "model",
            };
            let mut reply = self.line(line);
            reply.text = format!("(the unfinished {what} was dropped)\n{}", reply.text);
            return reply;
        }
        if !self.pending.is_empty() {
            self.pending.push('\n');
            self.pending.push_str(line);
            let complete = match &self.unfinished {
                Unfinished::Expression => ends_expression(&self.pending),
                Unfinished::Declaration => ends_declaration(&self.pending),
                Unfinished::Model(name) => ends_model(line, name),
            };
            return if complete {
                self.finish()
            } else {
                Reply::default()
            };
        }
        let trimmed = line.trim();
        if trimmed.trim_matches(';').trim().is_empty() || trimmed.starts_with("//") {
            return Reply::default();
        }
        if let Some(command) = trimmed.strip_prefix(':') {
            return self.command(command);
        }
        if self.is_bare_command(trimmed) {
            return self.command(trimmed);
        }
        if let Some(name) = starts_model(trimmed) {
            if ends_model(line, name) {
                return self.typed_model(line);
            }
            self.pending = line.to_string();
            self.unfinished = Unfinished::Model(name.to_string());
            return Reply::default();
        }
        let declaration = looks_like_declaration(trimmed);
        let complete = if declaration {
            ends_declaration(trimmed)
        } else {
            ends_expression(trimmed)
        };
        if !complete {
            self.pending = line.to_string();
            self.unfinished = if declaration {
                Unfinished::Declaration
            } else {
                Unfinished::Expression
            };
            return Reply::default();
        }
        if declaration {
            return self.declarations(line);
        }
        self.expression(trimmed)
    }

    /// Whether `line` is a command typed without its colon, as OMShell's and Python's
    /// prompts take `quit` and `help`: its first word names a command (or is `exit`), and
    /// the line is no declaration (those end with `;`) and no name of the model's.
    fn is_bare_command(&self, line: &str) -> bool {
        let first = line.split_whitespace().next().unwrap_or("");
        (first == "exit" || COMMANDS.iter().any(|(c, _, _)| &c[1..] == first))
            && !line.ends_with(';')
            && !(first == line && self.session.names().iter().any(|n| n == first))
    }

    /// Loads a model file, as `:load` does.
    pub fn load(&mut self, path: &Path) -> Reply {
        self.replace_model(Some(path), |s| s.load_file(path))
    }

    /// A whole model typed at the prompt.
    fn typed_model(&mut self, text: &str) -> Reply {
        self.replace_model(None, |s| s.load_text("<typed model>", text))
    }

    /// Loads a model in place of the one loaded. One that does not load leaves the model
    /// before as it was, with its changes, its values and its last run, as OMShell's
    /// `loadFile` does.
    fn replace_model(
        &mut self,
        file: Option<&Path>,
        load: impl FnOnce(&mut Session) -> crate::diagnostics::Result<&crate::pipeline::Analysis>,
    ) -> Reply {
        let before = self
            .session
            .analysis()
            .map(|a| a.model.name.clone())
            .ok()
            .map(|name| (name, self.session.clone()));
        let warnings = load(&mut self.session).map(|a| a.warnings.clone());
        match warnings {
            Ok(warnings) => {
                self.last_run = None;
                self.file = file.map(Path::to_path_buf);
                let mut text = self.warnings(&warnings);
                text.push_str(&self.summary());
                Reply::text(text)
            }
            Err(d) => {
                let mut text = self.errors(&d);
                match before {
                    Some((name, session)) => {
                        self.session = session;
                        text.push_str(&format!("`{name}` is still loaded, as it was\n"));
                    }
                    None => self.last_run = None,
                }
                Reply::text(text)
            }
        }
    }

    fn command(&mut self, command: &str) -> Reply {
        let (name, rest) = command
            .split_once(char::is_whitespace)
            .map_or((command, ""), |(n, r)| (n, r.trim()));
        match name {
            "load" | "l" if !rest.is_empty() => self.load(Path::new(rest)),
            "reload" | "r" => match self.file.clone() {
                Some(f) => self.load(&f),
                None => self.usage("no file was loaded", "load one with `:load FILE`"),
            },
            "check" | "c" => self.with_model(|r| r.summary()),
            "eq" | "equations" => {
                let style = match rest {
                    "campg" => Style::Campg,
                    "" | "element" => Style::Element,
                    _ => {
                        return self.usage(
                            format!("`:eq {rest}`: no such style"),
                            "write `:eq` or `:eq campg`",
                        )
                    }
                };
                self.answer(self.session.equations_text(style))
            }
            "causality" => {
                let a = self.session.analysis().map(report::causality_text);
                self.answer(a)
            }
            "params" | "p" => self.answer(self.session.parameters().map(|ps| {
                ps.iter()
                    .map(|(n, v)| format!("{n} = {}\n", report::format_value(*v)))
                    .collect()
            })),
            "set" | "s" => self.set(rest),
            "sim" | "simulate" => self.simulate(rest),
            "show" => self.show(rest),
            "plot" => self.plot(rest),
            "graph" => self.graph(rest),
            "linear" => self.linear(),
            "tf" => self.transfer(rest),
            "modes" => self.modes(),
            "del" | "delete" | "remove" if !rest.is_empty() => {
                let removed = self.session.remove(rest).map(|_| ());
                self.changed(removed)
            }
            "undo" => {
                let undone = self.session.undo().map(|_| ());
                self.changed(undone)
            }
            "save" if !rest.is_empty() => self.save(Path::new(rest)),
            "help" | "h" | "?" => Reply::text(help(rest)),
            "quit" | "q" | "exit" => Reply {
                text: String::new(),
                quit: true,
            },
            _ => {
                let known = COMMANDS.iter().map(|(c, _, _)| &c[1..]);
                match COMMANDS.iter().find(|(c, _, _)| &c[1..] == name) {
                    // Known, but its argument is missing.
                    Some((c, args, _)) => {
                        self.usage(format!("`{c}` needs {args}"), format!("write `{c} {args}`"))
                    }
                    None => {
                        let hint = match closest(name, known) {
                            Some(c) => format!("did you mean `:{c}`? `:help` lists the commands"),
                            None => "`:help` lists the commands".to_string(),
                        };
                        self.usage(format!("`:{name}` is not a command"), hint)
                    }
                }
            }
        }
    }

    /// Declarations typed at the prompt, added to the model.
    fn declarations(&mut self, text: &str) -> Reply {
        let added = self.session.add(text).map(|_| ());
        self.changed(added)
    }

    /// After a change to the model: its summary, or why it was refused.
    fn changed(&mut self, result: crate::diagnostics::Result<()>) -> Reply {
        match result {
            Ok(()) => {
                self.last_run = None;
                self.with_model(|r| r.summary())
            }
            Err(d) => {
                let mut text = self.errors(&d);
                if self.session.draft_errors().is_some() {
                    text.push_str("the model is not complete yet: go on changing it, or `:undo`\n");
                }
                Reply::text(text)
            }
        }
    }

    fn set(&mut self, rest: &str) -> Reply {
        let Some((name, value)) = rest.split_once('=').filter(|(n, _)| !n.trim().is_empty()) else {
            return self.usage(
                format!("`:set {rest}` sets nothing"),
                "write `:set NAME = VALUE`",
            );
        };
        let (name, value) = (name.trim(), value.trim());
        if value.is_empty() {
            return self.usage(
                format!("`:set {name} =` gives no value"),
                "give a number or an expression of the parameters",
            );
        }
        // What is wrong with the value, named (`mm` has no value here: did you mean `m`?).
        let v = match self.evaluate_text(value) {
            Ok(v) => v,
            Err(d) => return Reply::text(self.errors(&d)),
        };
        if !v.is_finite() {
            return self.usage(
                format!(
                    "`{value}` is {}, not a finite value",
                    report::format_value(v)
                ),
                "give a parameter a finite value",
            );
        }
        match self.session.set(name, v) {
            Ok(()) => Reply::text(format!("{name} = {}\n", report::format_value(v))),
            Err(d) => Reply::text(self.errors(&[d])),
        }
    }

    fn simulate(&mut self, rest: &str) -> Reply {
        let stop = match rest {
            "" => None,
            s => match s.parse::<f64>() {
                Ok(t) if t.is_finite() => Some(t),
                _ => {
                    return self.usage(
                        format!("`:sim {s}`: the stop time is not a number"),
                        "write `:sim` or `:sim 2.5`",
                    )
                }
            },
        };
        if let Some(d) = self.session.draft_errors() {
            return Reply::text(self.errors(d) + DRAFT);
        }
        self.cancel
            .store(false, std::sync::atomic::Ordering::SeqCst);
        let options = SimulationOptions {
            stop,
            cancel: Some(self.cancel.clone()),
            ..SimulationOptions::default()
        };
        match self.session.simulate(&options) {
            Ok(run) => {
                let mut text = self.warnings(&run.warnings);
                let (first, last) = (run.times.first(), run.times.last());
                if let (Some(a), Some(b)) = (first, last) {
                    // A run without variables has no steps of its own, only its clock's.
                    let steps = if run.solver == crate::solve::NOTHING_TO_INTEGRATE {
                        String::new()
                    } else {
                        format!("{} steps, ", run.stats.steps)
                    };
                    text.push_str(&format!(
                        "t = {} … {}: {} rows, {steps}{} events ({}); `:show` for the values\n",
                        report::format_value(*a),
                        report::format_value(*b),
                        run.times.len(),
                        run.events.len(),
                        run.solver
                    ));
                }
                self.last_run = Some(run);
                Reply::text(text)
            }
            Err(d) => Reply::text(self.errors(&d)),
        }
    }

    fn show(&self, rest: &str) -> Reply {
        let (run, items) = match self.columns_of_run(rest) {
            Ok(x) => x,
            Err(reply) => return reply,
        };
        let chosen = columns(run, &items);
        let rows: Vec<_> = report::summarise(run)
            .into_iter()
            .enumerate()
            .filter(|(i, _)| chosen.contains(i))
            .map(|(_, row)| row)
            .collect();
        Reply::text(report::summary_text(&rows))
    }

    fn graph(&self, rest: &str) -> Reply {
        let a = match self.session.analysis() {
            Ok(a) => a,
            Err(d) => return self.answer(Err(d)),
        };
        let file = match rest.strip_prefix("to ").map(str::trim) {
            None if rest.is_empty() => return self.answer(Ok(report::graph_dot(a))),
            Some(file) if file.ends_with(".svg") || file.ends_with(".dot") => file,
            _ => {
                let message = format!("`:graph {rest}`: write `:graph` or `:graph to FILE`");
                let help = "FILE.svg: bgl draws the graph; FILE.dot: Graphviz draws it";
                return self.usage(message, help);
            }
        };
        let text = if file.ends_with(".svg") {
            report::graph_svg(a, false)
        } else {
            report::graph_dot(a)
        };
        match report::write_atomic(Path::new(file), text.as_bytes()) {
            Ok(()) => Reply::text(format!("wrote {file}\n")),
            Err(e) => self.usage(
                format!("cannot write `{file}`: {e}"),
                "give a path in a folder that exists and can be written",
            ),
        }
    }

    fn plot(&self, rest: &str) -> Reply {
        let (names, file) = match rest.rsplit_once(" to ") {
            Some((names, file)) => (names, Some(Path::new(file.trim()))),
            None => match rest.strip_prefix("to ") {
                Some(file) => ("", Some(Path::new(file.trim()))),
                None => (rest, None),
            },
        };
        let (run, items) = match self.columns_of_run(names) {
            Ok(x) => x,
            Err(reply) => return reply,
        };
        let chosen = run.only(&columns(run, &items));
        let Some(path) = file else {
            let columns: Vec<(&str, Vec<f64>)> = (0..chosen.names.len())
                .filter_map(|i| {
                    chosen
                        .column(&chosen.names[i])
                        .map(|c| (chosen.names[i].as_str(), c))
                })
                .collect();
            return Reply::text(report::text_plot(&chosen.times, &columns));
        };
        let panels = report::select_panels(&chosen.names, &items);
        let (title, units) = match self.session.analysis() {
            Ok(a) => (a.model.name.clone(), report::column_units(&a.model)),
            Err(_) => Default::default(),
        };
        let written = report::trajectory_svg(&chosen, &title, &panels, &units)
            .map_err(std::io::Error::other)
            .and_then(|svg| report::write_atomic(path, svg.as_bytes()));
        match written {
            Ok(()) => Reply::text(format!(
                "plotted {} to {}\n",
                chosen.names.join(", "),
                path.display()
            )),
            Err(e) => self.usage(
                format!("cannot write `{}`: {e}", path.display()),
                "give a path in a folder that exists and can be written",
            ),
        }
    }

    /// The last run and what `rest` asks of it: names or patterns, `+` joining columns
    /// into one panel, as `--vars` takes them; each checked against the run's columns.
    fn columns_of_run(&self, rest: &str) -> Result<(&Trajectory, Vec<String>), Reply> {
        let Some(run) = &self.last_run else {
            return Err(self.usage("there is no run yet", "simulate first with `:sim`"));
        };
        let items: Vec<String> = rest.split_whitespace().map(String::from).collect();
        match report::select_columns(&run.names, &items) {
            Ok(_) => Ok((run, items)),
            Err(d) => Err(Reply::text(self.errors(&[d]))),
        }
    }

    fn linear(&self) -> Reply {
        self.linearised(
            |_| Ok(Needs::All),
            |a, lin, num, _| report::linear_text(a, lin, Some(num), Style::Element),
        )
    }

    fn modes(&self) -> Reply {
        self.linearised(
            |lin| analysis::modal_limit(lin.states.len(), "modes").map(|()| Needs::Dynamics),
            |_, lin, num, _| match analysis::modes(&num.a) {
                Some(modes) => report::modes_text(lin, &modes),
                None => analysis::unconverged().message,
            },
        )
    }

    fn transfer(&self, rest: &str) -> Reply {
        let [input, output] = rest.split_whitespace().collect::<Vec<_>>()[..] else {
            return self.usage(
                "`:tf` needs an input and an output",
                "write `:tf INPUT OUTPUT`, as `:linear` names them",
            );
        };
        let channel = |lin: &analysis::Linear| match (lin.input(input), lin.output(output)) {
            (Some(i), Some(o)) => analysis::modal_limit(lin.states.len(), "transfer functions")
                .map(|()| Needs::Channel(i, o)),
            _ => Err(Diagnostic::error(
                code::USAGE,
                format!("`{input}` → `{output}` is not a channel of the linear model"),
            )
            .help(format!(
                "the inputs are {}; the outputs {}",
                lin.inputs.join(", "),
                lin.outputs.join(", ")
            ))),
        };
        self.linearised(channel, |a, lin, num, needs| match needs {
            Needs::Channel(i, o) => {
                let tf = match analysis::transfer_function(lin, num, i, o, false) {
                    Ok(tf) => tf,
                    Err(d) => return self.errors(&[d]),
                };
                let text = report::transfer_text(a, &tf, Style::Element);
                match analysis::inaccurate(&tf) {
                    Some(w) => text + &self.errors(&[w]),
                    None => text,
                }
            }
            _ => String::new(),
        })
    }

    /// The model linearised once at its start; `needs` says (from the linear model) what
    /// the answer reads, which is checked to be finite, then shown.
    fn linearised(
        &self,
        needs: impl FnOnce(&analysis::Linear) -> Result<Needs, Diagnostic>,
        show: impl FnOnce(
            &crate::pipeline::Analysis,
            &analysis::Linear,
            &analysis::Numeric,
            Needs,
        ) -> String,
    ) -> Reply {
        if let Some(d) = self.session.draft_errors() {
            return Reply::text(self.errors(d) + DRAFT);
        }
        let result = self.session.analysis().and_then(|a| {
            let (lin, num) = self
                .session
                .linearise(&OperatingPoint::Start, Style::Element)?;
            let needs = needs(&lin).map_err(|d| vec![d])?;
            analysis::finite(a, &lin, &num, needs)?;
            Ok(show(a, &lin, &num, needs))
        });
        self.answer(result)
    }

    fn save(&self, path: &Path) -> Reply {
        match self.session.model_text() {
            Ok(text) => match report::write_atomic(path, text.as_bytes()) {
                Ok(()) => Reply::text(format!("saved {}\n", path.display())),
                Err(e) => self.usage(
                    format!("cannot write `{}`: {e}", path.display()),
                    "give a path in a folder that exists and can be written",
                ),
            },
            Err(d) => Reply::text(self.errors(&d)),
        }
    }

    /// A bare expression: its value from the parameters and the end of the last run.
    fn expression(&mut self, text: &str) -> Reply {
        match self.evaluate_text(text) {
            Ok(v) => Reply::text(format!("{}\n", report::format_value(v))),
            Err(d) => Reply::text(self.errors(&d)),
        }
    }

    fn evaluate_text(&mut self, text: &str) -> crate::diagnostics::Result<f64> {
        // `k/m;` as a declaration would end: the `;` is not part of the value.
        let text = text.trim().trim_end_matches(';');
        let mut names: Vec<(String, f64)> = self.session.parameters().unwrap_or_default();
        let mut end = None;
        if let Some(run) = &self.last_run {
            if let (Some(t), Some(row)) = (run.times.last(), run.rows.last()) {
                names.push(("time".to_string(), *t));
                names.extend(run.names.iter().cloned().zip(row.iter().copied()));
                // `der(x)`: each state's rate there.
                let rates = self.session.rates(*t, row).unwrap_or_default();
                let states = run.names.iter().zip(rates);
                names.extend(states.map(|(n, r)| (format!("der({n})"), r)));
                let count = self
                    .session
                    .analysis()
                    .map_or(0, |a| a.equations.states.len());
                end = Some((*t, row[..count.min(row.len())].to_vec()));
            }
        }
        let expr = self.session.parse_expression(text)?;
        let unknown = match evaluate::evaluate(&expr, &names) {
            Ok(v) => return Ok(v),
            Err(d) => d,
        };
        // Any other variable of the model (`c.capacitor.e`, `r.a.f`, `bond[3].f`): from
        // the model's own equations at the run's end.
        let Some((t, states)) = end.filter(|_| unknown.code == code::UNKNOWN_NAME) else {
            return Err(vec![unknown]);
        };
        // Where the model does not know the name either, the prompt's own message says
        // what it might be (a column, a rate).
        let Ok(value) = self.session.value_at(&expr, t, &states) else {
            return Err(vec![unknown]);
        };
        match value {
            // NaN from a DAE's unknowns, which the columns do not hold (a NaN of the
            // model's own arithmetic, `x/0`, is printed as it is).
            v if v.is_nan() && self.reads_algebraic() => Err(vec![Diagnostic::error(
                code::UNKNOWN_NAME,
                format!("`{}` has no value: it reads the model's algebraic unknowns, which a run does not keep", text.trim()),
            )
            .primary(expr.span, "read at the last run's end")
            .help("declare an output of it, and `:sim` again")]),
            v => Ok(v),
        }
    }

    /// Whether the loaded model has algebraic unknowns, which a run's columns lack.
    fn reads_algebraic(&self) -> bool {
        self.session
            .analysis()
            .is_ok_and(|a| !a.equations.algebraic.is_empty())
    }

    fn with_model(&self, f: impl FnOnce(&Repl) -> String) -> Reply {
        if let Some(d) = self.session.draft_errors() {
            return Reply::text(self.errors(d) + DRAFT);
        }
        match self.session.analysis() {
            Ok(_) => Reply::text(f(self)),
            Err(d) => Reply::text(self.errors(&d)),
        }
    }

    fn summary(&self) -> String {
        self.session
            .analysis()
            .map(|a| report::model_summary(a) + "\n")
            .unwrap_or_default()
    }

    fn answer(&self, result: crate::diagnostics::Result<String>) -> Reply {
        if let Some(d) = self.session.draft_errors() {
            return Reply::text(self.errors(d) + DRAFT);
        }
        match result {
            Ok(text) => Reply::text(text),
            Err(d) => Reply::text(self.errors(&d)),
        }
    }

    fn usage(&self, message: impl Into<String>, help: impl Into<String>) -> Reply {
        Reply::text(self.errors(&[Diagnostic::error(code::USAGE, message).help(help)]))
    }

    fn errors(&self, d: &[Diagnostic]) -> String {
        let worst = match (self.failure.get(), category(d)) {
            (Some(Category::Model), _) | (_, Some(Category::Model)) => Some(Category::Model),
            (a, b) => a.or(b),
        };
        self.failure.set(worst);
        render(d, self.session.sources(), self.color)
    }

    fn warnings(&self, d: &[Diagnostic]) -> String {
        if d.is_empty() {
            String::new()
        } else {
            render(d, self.session.sources(), self.color)
        }
    }
}

/// Completions for the word before `pos` in `line`: the commands after a `:`, else those
/// of `names` (what [`Session::names`] gives) that it begins; with where the word starts.
pub fn completions(line: &str, pos: usize, names: &[String]) -> (usize, Vec<String>) {
    let before = line.get(..pos).unwrap_or(line);
    let start = before
        .rfind(|c: char| !(c.is_alphanumeric() || "_.:".contains(c)))
        .map_or(0, |i| i + c_len(before, i));
    let word = &before[start..];
    let mut found: Vec<String> = if word.starts_with(':') {
        COMMANDS
            .iter()
            .map(|(c, _, _)| c.to_string())
            .filter(|c| c.starts_with(word))
            .collect()
    } else {
        names
            .iter()
            .filter(|c| c.starts_with(word))
            .cloned()
            .collect()
    };
    found.sort();
    found.dedup();
    (start, found)
}

/// The length of the character at byte `i`.
fn c_len(text: &str, i: usize) -> usize {
    text[i..].chars().next().map_or(1, char::len_utf8)
}

/// `:help`, or one command's line.
fn help(command: &str) -> String {
    let line =
        |(c, args, what): &(&str, &str, &str)| format!("  {:<28} {what}\n", format!("{c} {args}"));
    if !command.is_empty() {
        let name = command.trim_start_matches(':');
        if let Some(c) = COMMANDS.iter().find(|(c, _, _)| &c[1..] == name) {
            return line(c);
        }
    }
    let mut out = String::new();
    if !command.is_empty() {
        let known = COMMANDS.iter().map(|(c, _, _)| &c[1..]);
        let name = command.trim_start_matches(':');
        out.push_str(&format!("`:{name}` is not a command"));
        if let Some(c) = closest(name, known) {
            out.push_str(&format!(" (did you mean `:{c}`?)"));
        }
        out.push_str(". ");
    }
    out.push_str("Commands (the colon may be left out: `sim 10`, `quit`):\n");
    COMMANDS.iter().for_each(|c| out.push_str(&line(c)));
    out.push_str(
        "Declarations change the model: `R leak(R = 1e4);`, `bond v -> leak;`.\n\
         A model typed whole, `model Name` to `end Name;`, replaces the one loaded.\n\
         An expression is evaluated: `k/m`, or `mass.p/m`, the rate `der(mass.p)` and any\n\
         variable of the model (`spring.e`, `r.a.f`, `x + bond[3].f`) at the end of the\n\
         last run.\n",
    );
    out
}

/// Whether a line starts a declaration rather than an expression: a keyword, or a type
/// and a name (`R leak(…)`, `Mechanical.Mass cart;`, `0 j;`).
fn looks_like_declaration(line: &str) -> bool {
    const KEYWORDS: &[&str] = &[
        "parameter",
        "bond",
        "table",
        "output",
        "input",
        "state",
        "der",
        "experiment",
        "import",
        "port",
    ];
    let mut words = line.split_whitespace();
    let first = words.next().unwrap_or("");
    let first_word = first
        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '.'))
        .next()
        .unwrap_or("");
    // `der(x) = …;` declares a rate; `der(x)` alone asks for the last run's.
    if first_word == "der" {
        let after = line
            .split_once(')')
            .map_or("", |(_, rest)| rest.trim_start());
        return after.starts_with('=') && !after.starts_with("==");
    }
    // `bond[3].f` is a bond's variable; a bond is declared `bond a -> b` or `bond 3: …`.
    if first_word == "bond"
        && line.trim_start()["bond".len()..]
            .trim_start()
            .starts_with('[')
    {
        return false;
    }
    if KEYWORDS.contains(&first_word) {
        return true;
    }
    if matches!(first_word, "if" | "not") {
        return false;
    }
    // `Type name…` (or a junction, `0 j;`): a type and then a name.
    let second = words.next().unwrap_or("");
    let is_name = |w: &str| {
        w.chars()
            .next()
            .is_some_and(|c| c.is_alphabetic() || c == '_')
    };
    if first == "0" || first == "1" {
        return is_name(second);
    }
    is_name(first)
        && first
            .chars()
            .all(|c| c.is_alphanumeric() || c == '_' || c == '.')
        && is_name(second)
        && !matches!(second, "and" | "or" | "then" | "else")
}

/// The name of the model that `line` starts (`model Tank`, `model Tank "a tank"`).
fn starts_model(line: &str) -> Option<&str> {
    let mut words = line.split_whitespace();
    (words.next() == Some("model"))
        .then(|| words.next())
        .flatten()
        .filter(|name| name.chars().all(|c| c.is_alphanumeric() || c == '_'))
}

/// Whether `line` ends the model `name`: it ends with `end name;` (a comment after it
/// aside), alone or after the model's last declaration, or its whole text on one line.
fn ends_model(line: &str, name: &str) -> bool {
    let code = line.split("//").next().unwrap_or("").trim_end();
    let Some(rest) = code.strip_suffix(';').map(str::trim_end) else {
        return false;
    };
    let Some(rest) = rest.strip_suffix(name) else {
        return false;
    };
    if !rest.ends_with(char::is_whitespace) {
        return false;
    }
    rest.trim_end()
        .strip_suffix("end")
        .is_some_and(|before| before.is_empty() || before.ends_with([' ', '\t', ';']))
}

/// Whether declarations end here: the last thing typed is a `;` outside parentheses and
/// strings.
fn ends_declaration(text: &str) -> bool {
    let (closed, last) = brackets_closed(text);
    closed && last == ';'
}

/// Whether an expression typed so far is complete: its brackets closed and no operator
/// or keyword at its end waiting for an operand (`k *`, `if x > 0 then`).
fn ends_expression(text: &str) -> bool {
    const WAITING: &[&str] = &["and", "or", "not", "if", "then", "else"];
    let (closed, last) = brackets_closed(text);
    let last_word = text.split_whitespace().last().unwrap_or("");
    closed && !"+-*/^(,<>=".contains(last) && !WAITING.contains(&last_word)
}

/// Whether every bracket and string of `text` is closed, and its last character that is
/// not white space.
fn brackets_closed(text: &str) -> (bool, char) {
    let (mut depth, mut quoted, mut last) = (0i32, false, ' ');
    for c in text.chars() {
        match c {
            '"' => quoted = !quoted,
            '(' | '[' if !quoted => depth += 1,
            ')' | ']' if !quoted => depth -= 1,
            _ => {}
        }
        if !c.is_whitespace() {
            last = c;
        }
    }
    (!quoted && depth <= 0, last)
}
