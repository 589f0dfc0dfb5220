//! User-facing errors: a code, a message, labelled spans and help, rendered with ariadne
//! (the only file that touches it) or as JSON.

use crate::source::{Sources, Span};
use ariadne::{Color, Config, IndexType, Label as AriadneLabel, Report, ReportKind};
use serde_json::{json, Value};

/// Every diagnostic code bgl emits, by what it means.
pub mod code {
    pub const SYNTAX: &str = "E0101";
    pub const UNEXPECTED_EOF: &str = "E0102";
    pub const INVALID_CHARACTER: &str = "E0103";
    pub const UNTERMINATED: &str = "E0104";
    pub const END_NAME_MISMATCH: &str = "E0105";
    pub const BAD_JUNCTION_KIND: &str = "E0106";
    pub const BAD_BOND_NUMBER: &str = "E0107";

    pub const UNKNOWN_NAME: &str = "E0201";
    pub const DUPLICATE_NAME: &str = "E0202";
    pub const UNKNOWN_TYPE: &str = "E0203";
    pub const MISSING_ARGUMENT: &str = "E0204";
    pub const UNKNOWN_ARGUMENT: &str = "E0205";
    pub const DUPLICATE_ARGUMENT: &str = "E0206";
    pub const RESERVED_NAME: &str = "E0207";
    pub const BAD_CALL: &str = "E0208";
    pub const PARAMETER_CYCLE: &str = "E0209";
    pub const NOT_CONSTANT: &str = "E0210";
    pub const BAD_EXPERIMENT: &str = "E0211";
    pub const MODEL_COUNT: &str = "E0212";
    pub const BAD_TABLE: &str = "E0213";
    pub const RECURSIVE_COMPONENT: &str = "E0214";
    pub const PORT: &str = "E0308";

    pub const UNKNOWN_BOND_END: &str = "E0301";
    pub const BOND_TO_PARAMETER: &str = "E0302";
    pub const BOND_COUNT: &str = "E0303";
    pub const LONELY_JUNCTION: &str = "E0304";
    pub const TWO_PORT_DIRECTION: &str = "E0305";
    pub const DUPLICATE_BOND_NUMBER: &str = "E0306";
    pub const SELF_BOND: &str = "E0307";

    pub const CAUSAL_CONFLICT: &str = "E0401";
    pub const ALGEBRAIC_LOOP: &str = "E0403";
    pub const INVERSE_LAW: &str = "E0404";
    pub const SINGULAR: &str = "E0405";

    pub const SOLVER_FAILURE: &str = "E0501";
    pub const NON_FINITE: &str = "E0502";
    pub const STOP_NEVER: &str = "W0503";
    pub const START_IGNORED: &str = "W0504";

    pub const NO_STEADY_STATE: &str = "E0701";
    pub const UNKNOWN_SIGNAL: &str = "E0702";
    pub const NOT_DIFFERENTIABLE: &str = "E0703";

    pub const USAGE: &str = "E0601";
    pub const IO: &str = "E0602";
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    pub span: Span,
    pub message: String,
    pub primary: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    pub labels: Vec<Label>,
    pub help: Option<String>,
    pub notes: Vec<String>,
}

/// What every stage returns.
pub type Result<T> = std::result::Result<T, Vec<Diagnostic>>;

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            labels: Vec::new(),
            help: None,
            notes: Vec::new(),
        }
    }

    pub fn warning(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message)
        }
    }

    /// The main place the problem is.
    pub fn primary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
            primary: true,
        });
        self
    }

    /// A place that explains the problem.
    pub fn secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
            primary: false,
        });
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    pub fn note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// Renders diagnostics as text, with colour when `color` is set.
pub fn render(diagnostics: &[Diagnostic], sources: &Sources, color: bool) -> String {
    let mut out = Vec::new();
    for d in diagnostics {
        render_one(d, sources, color, &mut out);
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn render_one(d: &Diagnostic, sources: &Sources, color: bool, out: &mut Vec<u8>) {
    let kind = match d.severity {
        Severity::Error => ReportKind::Error,
        Severity::Warning => ReportKind::Warning,
    };
    let Some(anchor) = d.labels.iter().find(|l| l.primary).or(d.labels.first()) else {
        // Nothing in the source to point at (a usage or I/O error).
        let word = if d.is_error() { "Error" } else { "Warning" };
        out.extend(format!("[{}] {}: {}\n", d.code, word, d.message).into_bytes());
        if let Some(help) = &d.help {
            out.extend(format!("    Help: {help}\n").into_bytes());
        }
        for note in &d.notes {
            out.extend(format!("    Note: {note}\n").into_bytes());
        }
        return;
    };
    let id = |span: Span| sources.get(span.file).name.clone();
    let range = |span: Span| {
        let span = sources.clamp(span);
        span.start as usize..span.end as usize
    };
    let mut report = Report::build(kind, (id(anchor.span), range(anchor.span)))
        .with_code(d.code)
        .with_message(&d.message)
        .with_config(
            Config::default()
                .with_color(color)
                .with_index_type(IndexType::Byte),
        );
    // In source order: ariadne starts a new section whenever a label goes back a line.
    let mut labels: Vec<&Label> = d.labels.iter().collect();
    labels.sort_by_key(|l| (l.span.file, l.span.start, l.span.end));
    for label in labels {
        let mut l =
            AriadneLabel::new((id(label.span), range(label.span))).with_message(&label.message);
        if color {
            l = l.with_color(if label.primary {
                Color::Red
            } else {
                Color::Blue
            });
        }
        report = report.with_label(l);
    }
    if let Some(help) = &d.help {
        report = report.with_help(help);
    }
    for note in &d.notes {
        report = report.with_note(note);
    }
    let cache = ariadne::sources(sources.files().map(|f| (f.name.clone(), f.text.clone())));
    // Writing into a Vec cannot fail; a failure would only lose this one report.
    let _ = report.finish().write(cache, &mut *out);
}

/// Diagnostics as JSON objects with byte offsets and 1-based lines and columns.
pub fn to_json(diagnostics: &[Diagnostic], sources: &Sources) -> Value {
    Value::Array(
        diagnostics
            .iter()
            .map(|d| {
                let labels: Vec<Value> = d
                    .labels
                    .iter()
                    .map(|l| {
                        let (line, column) = sources.line_col(l.span.file, l.span.start);
                        let (end_line, end_column) = sources.line_col(l.span.file, l.span.end);
                        json!({
                            "file": sources.get(l.span.file).name,
                            "start": l.span.start,
                            "end": l.span.end,
                            "line": line,
                            "column": column,
                            "end_line": end_line,
                            "end_column": end_column,
                            "message": l.message,
                            "primary": l.primary,
                        })
                    })
                    .collect();
                json!({
                    "code": d.code,
                    "severity": match d.severity { Severity::Error => "error", Severity::Warning => "warning" },
                    "message": d.message,
                    "labels": labels,
                    "help": d.help,
                    "notes": d.notes,
                })
            })
            .collect(),
    )
}
