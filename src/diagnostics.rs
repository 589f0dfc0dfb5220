//! User-facing errors: a code, a message, labelled spans and help, rendered with ariadne
//! (the only file that touches it) or as JSON.

use crate::source::{Sources, Span};
use ariadne::{Color, Config, IndexType, Label as AriadneLabel, Report, ReportKind};
use serde_json::{json, Value};

/// Every diagnostic code bgl emits, by what it means.
pub mod code {
    use super::Code;

    pub const SYNTAX: Code = Code::model(101);
    pub const UNEXPECTED_EOF: Code = Code::model(102);
    pub const INVALID_CHARACTER: Code = Code::model(103);
    pub const UNTERMINATED: Code = Code::model(104);
    pub const END_NAME_MISMATCH: Code = Code::model(105);
    pub const BAD_JUNCTION_KIND: Code = Code::model(106);
    pub const BAD_BOND_NUMBER: Code = Code::model(107);

    pub const UNKNOWN_NAME: Code = Code::model(201);
    pub const DUPLICATE_NAME: Code = Code::model(202);
    pub const UNKNOWN_TYPE: Code = Code::model(203);
    pub const MISSING_ARGUMENT: Code = Code::model(204);
    pub const UNKNOWN_ARGUMENT: Code = Code::model(205);
    pub const DUPLICATE_ARGUMENT: Code = Code::model(206);
    pub const RESERVED_NAME: Code = Code::model(207);
    pub const BAD_CALL: Code = Code::model(208);
    pub const PARAMETER_CYCLE: Code = Code::model(209);
    pub const NOT_CONSTANT: Code = Code::model(210);
    pub const BAD_EXPERIMENT: Code = Code::model(211);
    pub const MODEL_COUNT: Code = Code::model(212);
    pub const BAD_TABLE: Code = Code::model(213);
    pub const RECURSIVE_COMPONENT: Code = Code::model(214);
    pub const SHADOWED: Code = Code::warning(215);
    pub const UNUSED: Code = Code::warning(216);
    pub const SUSPICIOUS_MODULUS: Code = Code::warning(217);
    pub const UNITS: Code = Code::warning(218);
    pub const BAD_UNIT: Code = Code::warning(219);
    pub const JUMP: Code = Code::warning(220);
    pub const NOTHING_TO_SHOW: Code = Code::warning(221);
    pub const PORT: Code = Code::model(308);

    pub const UNKNOWN_BOND_END: Code = Code::model(301);
    pub const BOND_TO_PARAMETER: Code = Code::model(302);
    pub const BOND_COUNT: Code = Code::model(303);
    pub const LONELY_JUNCTION: Code = Code::model(304);
    pub const TWO_PORT_DIRECTION: Code = Code::model(305);
    pub const DUPLICATE_BOND_NUMBER: Code = Code::model(306);
    pub const SELF_BOND: Code = Code::model(307);

    pub const CAUSAL_CONFLICT: Code = Code::model(401);
    pub const ALGEBRAIC_LOOP: Code = Code::model(403);
    pub const INVERSE_LAW: Code = Code::model(404);
    pub const SINGULAR: Code = Code::model(405);
    pub const VANISHING_DIVISOR: Code = Code::warning(406);

    pub const SOLVER_FAILURE: Code = Code::model(501);
    pub const NON_FINITE: Code = Code::model(502);
    pub const STOP_NEVER: Code = Code::warning(503);
    pub const START_IGNORED: Code = Code::warning(504);
    pub const ALIASED_EVENTS: Code = Code::warning(505);
    pub const LIMIT_FAILED: Code = Code::warning(506);
    pub const ENERGY: Code = Code::warning(507);
    pub const TABLE_RANGE: Code = Code::warning(508);
    pub const STIFF: Code = Code::warning(509);
    pub const DIVISOR_CROSSED: Code = Code::warning(510);

    pub const NO_STEADY_STATE: Code = Code::model(701);
    pub const UNKNOWN_SIGNAL: Code = Code::usage(702);
    pub const NOT_DIFFERENTIABLE: Code = Code::model(703);
    pub const ROUGH_OUTPUT: Code = Code::warning(704);
    pub const INACCURATE_POLYNOMIALS: Code = Code::warning(705);

    pub const CANNOT_EXPORT: Code = Code::model(801);
    pub const NO_COMPILER: Code = Code::usage(802);

    pub const BAD_DATA: Code = Code::usage(902);
    pub const FIT: Code = Code::warning(903);

    pub const USAGE: Code = Code::usage(601);
    pub const IO: Code = Code::usage(602);
    pub const INTERRUPTED: Code = Code::usage(603);

    /// Every code, for docs/errors.md and `bgl explain`.
    pub const ALL: &[Code] = &[
        SYNTAX,
        UNEXPECTED_EOF,
        INVALID_CHARACTER,
        UNTERMINATED,
        END_NAME_MISMATCH,
        BAD_JUNCTION_KIND,
        BAD_BOND_NUMBER,
        UNKNOWN_NAME,
        DUPLICATE_NAME,
        UNKNOWN_TYPE,
        MISSING_ARGUMENT,
        UNKNOWN_ARGUMENT,
        DUPLICATE_ARGUMENT,
        RESERVED_NAME,
        BAD_CALL,
        PARAMETER_CYCLE,
        NOT_CONSTANT,
        BAD_EXPERIMENT,
        MODEL_COUNT,
        BAD_TABLE,
        RECURSIVE_COMPONENT,
        SHADOWED,
        UNUSED,
        SUSPICIOUS_MODULUS,
        UNITS,
        BAD_UNIT,
        JUMP,
        NOTHING_TO_SHOW,
        PORT,
        UNKNOWN_BOND_END,
        BOND_TO_PARAMETER,
        BOND_COUNT,
        LONELY_JUNCTION,
        TWO_PORT_DIRECTION,
        DUPLICATE_BOND_NUMBER,
        SELF_BOND,
        CAUSAL_CONFLICT,
        ALGEBRAIC_LOOP,
        INVERSE_LAW,
        SINGULAR,
        VANISHING_DIVISOR,
        SOLVER_FAILURE,
        NON_FINITE,
        STOP_NEVER,
        START_IGNORED,
        ALIASED_EVENTS,
        LIMIT_FAILED,
        ENERGY,
        TABLE_RANGE,
        STIFF,
        DIVISOR_CROSSED,
        NO_STEADY_STATE,
        UNKNOWN_SIGNAL,
        NOT_DIFFERENTIABLE,
        ROUGH_OUTPUT,
        INACCURATE_POLYNOMIALS,
        CANNOT_EXPORT,
        NO_COMPILER,
        BAD_DATA,
        FIT,
        USAGE,
        IO,
        INTERRUPTED,
    ];
}

/// The entries of docs/errors.md: each code's meaning, a model that gives it, the fix.
const ERRORS_MD: &str = include_str!("../docs/errors.md");

/// The entry of docs/errors.md for a code (`E0201`, `w0506`), as `bgl explain` prints it.
pub fn explain(id: &str) -> Option<&'static str> {
    let heading = format!("## {} ", id.trim().to_uppercase());
    let start = ERRORS_MD.find(&heading)?;
    let rest = &ERRORS_MD[start..];
    let end = rest[3..].find("\n## ").map_or(rest.len(), |i| i + 4);
    Some(rest[..end].trim_end())
}

/// A diagnostic's code, `E0101` or `W0504`: its letter and first two digits say what
/// kind of problem it is (see docs/errors.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Code {
    number: u16,
    category: Category,
}

/// What a code means for the one who ran bgl: it decides the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Category {
    /// The model is wrong, or its run failed: exit 1.
    Model,
    /// The command was asked for something it cannot do (options, files): exit 2.
    Usage,
    /// Worth knowing; the work went on.
    Warning,
}

impl Code {
    const fn model(number: u16) -> Code {
        Code {
            number,
            category: Category::Model,
        }
    }

    const fn usage(number: u16) -> Code {
        Code {
            number,
            category: Category::Usage,
        }
    }

    const fn warning(number: u16) -> Code {
        Code {
            number,
            category: Category::Warning,
        }
    }

    /// `E0101`, or `W0504` for a warning.
    pub fn id(self) -> String {
        self.to_string()
    }

    pub const fn category(self) -> Category {
        self.category
    }
}

impl std::fmt::Display for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let letter = if self.category == Category::Warning {
            'W'
        } else {
            'E'
        };
        write!(f, "{letter}{:04}", self.number)
    }
}

impl PartialEq<&str> for Code {
    fn eq(&self, other: &&str) -> bool {
        self.id() == *other
    }
}

impl PartialEq<str> for Code {
    fn eq(&self, other: &str) -> bool {
        self.id() == other
    }
}

/// The category that decides how a command ends: usage errors alone are usage, any other
/// error is a model error, warnings alone are nothing.
pub fn category(diagnostics: &[Diagnostic]) -> Option<Category> {
    let errors = diagnostics.iter().filter(|d| d.is_error());
    let mut found = None;
    for d in errors {
        match d.code.category() {
            Category::Usage => found = found.or(Some(Category::Usage)),
            _ => return Some(Category::Model),
        }
    }
    found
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
    pub code: Code,
    pub severity: Severity,
    pub message: String,
    pub labels: Vec<Label>,
    pub help: Option<String>,
    pub notes: Vec<String>,
}

/// What every stage returns.
pub type Result<T> = std::result::Result<T, Vec<Diagnostic>>;

impl Diagnostic {
    pub fn error(code: Code, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            labels: Vec::new(),
            help: None,
            notes: Vec::new(),
        }
    }

    pub fn warning(code: Code, message: impl Into<String>) -> Diagnostic {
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

/// The most diagnostics [`render`] prints: a file of thousands of mistakes gets the first
/// ones and a count, as a compiler stops after a screenful, not an hour of text.
pub const SHOWN: usize = 50;

/// Renders diagnostics as text, with colour when `color` is set: the first [`SHOWN`] of
/// them, then how many more there are.
pub fn render(diagnostics: &[Diagnostic], sources: &Sources, color: bool) -> String {
    let mut out = Vec::new();
    // One cache for every report, holding only the files they point into.
    let mut cache = ariadne::FnCache::new(|name: &String| {
        sources
            .files()
            .find(|f| f.name == *name)
            .map(|f| f.text.as_str())
            .ok_or_else(|| format!("no source named {name}"))
    });
    for d in diagnostics.iter().take(SHOWN) {
        render_one(d, sources, color, &mut cache, &mut out);
    }
    if let Some(rest) = diagnostics.get(SHOWN..).filter(|r| !r.is_empty()) {
        let errors = rest.iter().filter(|d| d.is_error()).count();
        let warnings = rest.len() - errors;
        let count = |n: usize, what: &str| match n {
            0 => None,
            1 => Some(format!("1 more {what}")),
            n => Some(format!("{n} more {what}s")),
        };
        let more: Vec<String> = [count(errors, "error"), count(warnings, "warning")]
            .into_iter()
            .flatten()
            .collect();
        out.extend(
            format!(
                "... and {}, not shown: fix these first (`bgl check --format json` lists them all)\n",
                more.join(" and ")
            )
            .into_bytes(),
        );
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn render_one(
    d: &Diagnostic,
    sources: &Sources,
    color: bool,
    cache: &mut impl ariadne::Cache<String>,
    out: &mut Vec<u8>,
) {
    let kind = match d.severity {
        Severity::Error => ReportKind::Error,
        Severity::Warning => ReportKind::Warning,
    };
    // Labels in files these sources do not hold are left out rather than looked up.
    let known: Vec<&Label> = d
        .labels
        .iter()
        .filter(|l| sources.contains(l.span.file))
        .collect();
    let Some(&anchor) = known.iter().find(|l| l.primary).or(known.first()) else {
        // Nothing in the source to point at (a usage or I/O error).
        let word = if d.is_error() { "Error" } else { "Warning" };
        out.extend(format!("[{}] {}: {}\n", d.code, word, d.message).into_bytes());
        out.extend(format!("    Help: {}\n", help_line(d)).into_bytes());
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
    let mut labels = known;
    // The primary label's file first: the user's model before a library file it uses.
    labels.sort_by_key(|l| {
        (
            l.span.file != anchor.span.file,
            l.span.file,
            l.span.start,
            l.span.end,
        )
    });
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
    report = report.with_help(help_line(d));
    for note in &d.notes {
        report = report.with_note(note);
    }
    // Writing into a Vec cannot fail; a failure would only lose this one report.
    let _ = report.finish().write(cache, &mut *out);
}

/// A diagnostic's hint, with the command that explains its code.
fn help_line(d: &Diagnostic) -> String {
    match &d.help {
        Some(help) => format!("{help} (`bgl explain {}`)", d.code),
        None => format!(
            "`bgl explain {}` says what this means and how to fix it",
            d.code
        ),
    }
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
                    .filter(|l| sources.contains(l.span.file))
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
                    "code": d.code.id(),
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

/// The most names a message lists: a model of thousands of columns or parameters gets a
/// hint of a line or two, not all of them.
pub const LISTED: usize = 12;

/// `names` separated by commas, the first [`LISTED`] of them and how many more there are:
/// `a, b, c` or `a, b, …, l and 1988 more`.
pub fn listing<S: AsRef<str>>(names: impl IntoIterator<Item = S>) -> String {
    let mut text = String::new();
    let mut more = 0usize;
    for (i, n) in names.into_iter().enumerate() {
        if i >= LISTED {
            more += 1;
            continue;
        }
        if i > 0 {
            text.push_str(", ");
        }
        text.push_str(n.as_ref());
    }
    if more > 0 {
        text.push_str(&format!(" and {more} more"));
    }
    text
}

/// The candidate closest to `name`, if it is close enough to be a likely typo.
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let exact: Vec<char> = name.chars().collect();
    let folded: Vec<char> = name.chars().flat_map(char::to_lowercase).collect();
    let limit = (exact.len() / 3).max(1);
    let (mut row, mut other) = (Vec::new(), Vec::new());
    let mut best: Option<((usize, usize), &str)> = None;
    for c in candidates {
        other.clear();
        other.extend(c.chars().flat_map(char::to_lowercase));
        let Some(d) = distance(&folded, &other, limit, &mut row) else {
            continue;
        };
        // Between equally close names, the one closer in case too (`r`, not `R`, for `rr`).
        other.clear();
        other.extend(c.chars());
        let key = (
            d,
            distance(&exact, &other, usize::MAX, &mut row).unwrap_or(usize::MAX),
        );
        if best.is_none_or(|(k, _)| key < k) {
            best = Some((key, c));
        }
    }
    best.map(|(_, c)| c)
}

/// [`closest`] for a diagnostic that joins `so_far`: past the [`SHOWN`] that are printed no
/// one reads the hint, so thousands of unknown names do not each search every name.
pub fn closest_for<'a>(
    so_far: &[Diagnostic],
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    (so_far.len() < SHOWN)
        .then(|| closest(name, candidates))
        .flatten()
}

/// Levenshtein distance between `a` and `b`, or `None` once it must exceed `limit`;
/// `row` is scratch space kept between calls.
fn distance(a: &[char], b: &[char], limit: usize, row: &mut Vec<usize>) -> Option<usize> {
    if a.len().abs_diff(b.len()) > limit {
        return None;
    }
    row.clear();
    row.extend(0..=b.len());
    for (i, ca) in a.iter().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        let mut least = row[0];
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
            least = least.min(row[j + 1]);
        }
        // Every later row is at least this row's least.
        if least > limit {
            return None;
        }
    }
    Some(row[b.len()]).filter(|&d| d <= limit)
}

#[cfg(test)]
mod suggestion_tests {
    use super::*;

    #[test]
    fn listings_stop_at_a_dozen_names() {
        assert_eq!(listing(["a", "b", "c"]), "a, b, c");
        assert_eq!(listing(Vec::<String>::new()), "");
        let names: Vec<String> = (1..=2000).map(|i| format!("m{i}.p")).collect();
        let text = listing(&names);
        assert!(text.starts_with("m1.p, m2.p, "), "{text}");
        assert!(text.ends_with("m12.p and 1988 more"), "{text}");
        assert_eq!(listing(&names[..LISTED]).matches(", ").count(), LISTED - 1);
    }

    #[test]
    fn suggests_near_names_only() {
        assert_eq!(closest("k_1", ["k1", "m2", "b1"]), Some("k1"));
        assert_eq!(closest("zzz", ["k1", "m2"]), None);
        assert_eq!(closest("rr", ["R", "r"]), Some("r"));
        assert_eq!(closest("Mass", ["mas", "mass"]), Some("mass"));
        assert_eq!(closest("speed", ["sped", "spead", "xx"]), Some("sped"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    /// A label in a file these sources do not hold is left out, not looked up: the
    /// message and hint still print, as text and as JSON.
    #[test]
    fn a_label_outside_the_sources_is_left_out() {
        let span = Span {
            file: FileId(3),
            start: 0,
            end: 4,
        };
        let d = Diagnostic::error(code::USAGE, "a message")
            .primary(span, "here")
            .help("a hint");
        let sources = Sources::new();
        let text = render(std::slice::from_ref(&d), &sources, false);
        assert!(
            text.contains("a message") && text.contains("a hint"),
            "{text}"
        );
        let json = to_json(&[d], &sources);
        assert_eq!(
            json[0]["labels"].as_array().map(Vec::len),
            Some(0),
            "{json}"
        );
    }
}
