//! One open model file: its text, a session analysing it, its syntax tree (where it
//! parses, complete or not), and what the editor asks of it.

use super::position::Lines;
use crate::diagnostics::{Diagnostic, Severity};
use crate::graph::ElementKind;
use crate::source::{FileId, Span};
use crate::syntax::ast::{self, Statement};
use crate::Session;
use lsp_types as lsp;

pub struct Document {
    /// The file's name in messages (its path).
    pub name: String,
    session: Session,
    file: FileId,
    /// The last syntax tree of the text that parsed, and whether it is this text's.
    tree: Option<ast::File>,
    current: bool,
    diagnostics: Vec<Diagnostic>,
}

/// A place in one of the session's files.
pub struct Place {
    pub file: FileId,
    pub span: Span,
}

impl Document {
    pub fn new(name: String, text: &str, libraries: &[std::path::PathBuf]) -> Document {
        let (session, trouble) = match Session::with_libraries(libraries) {
            Ok(s) => (s, Vec::new()),
            Err(d) => (Session::new(), d),
        };
        let mut doc = Document {
            name,
            session,
            file: FileId(0),
            tree: None,
            current: false,
            diagnostics: Vec::new(),
        };
        doc.update(text);
        doc.diagnostics.extend(trouble);
        doc
    }

    /// Analyses the text anew.
    pub fn update(&mut self, text: &str) {
        self.diagnostics = match self.session.load_text(&self.name, text) {
            Ok(a) => a.warnings.clone(),
            Err(d) => d,
        };
        self.file = FileId(self.session.sources().len() as u32 - 1);
        // Half-typed text does not parse: the last tree that did still names things for
        // completion, but its places are not this text's.
        let parsed = crate::syntax::parse_file(self.session.sources(), self.file);
        self.current = parsed.is_ok();
        if let Ok(tree) = parsed {
            self.tree = Some(tree);
        }
    }

    pub fn file(&self) -> FileId {
        self.file
    }

    /// The session's name and text of a file.
    pub fn source(&self, file: FileId) -> (&str, &str) {
        let s = self.session.sources().get(file);
        (&s.name, &s.text)
    }

    fn text(&self) -> &str {
        self.source(self.file).1
    }

    pub fn lines(&self) -> Lines<'_> {
        Lines::new(self.text())
    }

    /// bgl's diagnostics as the protocol's: the range of each one's primary label in this
    /// file (the first line where it has none here), its code, its message with the
    /// labels' words and the help, the other labels as related places.
    pub fn diagnostics(&self, uri: &lsp::Uri) -> Vec<lsp::Diagnostic> {
        let lines = self.lines();
        self.diagnostics
            .iter()
            .map(|d| {
                let here = |l: &&crate::diagnostics::Label| l.span.file == self.file;
                let primary = d
                    .labels
                    .iter()
                    .filter(here)
                    .find(|l| l.primary)
                    .or_else(|| d.labels.iter().find(here));
                let range = primary.map_or_else(lsp::Range::default, |l| {
                    lines.range(l.span.start as usize, l.span.end as usize)
                });
                let mut message = d.message.clone();
                if let Some(l) = primary.filter(|l| !l.message.is_empty()) {
                    message += &format!(": {}", l.message);
                }
                if let Some(h) = &d.help {
                    message += &format!("\nhelp: {h}");
                }
                let related: Vec<lsp::DiagnosticRelatedInformation> = d
                    .labels
                    .iter()
                    .filter(here)
                    .filter(|l| !std::ptr::eq(*l, primary.map_or(std::ptr::null(), |p| p)))
                    .map(|l| lsp::DiagnosticRelatedInformation {
                        location: lsp::Location::new(
                            uri.clone(),
                            lines.range(l.span.start as usize, l.span.end as usize),
                        ),
                        message: l.message.clone(),
                    })
                    .collect();
                lsp::Diagnostic {
                    range,
                    severity: Some(match d.severity {
                        Severity::Error => lsp::DiagnosticSeverity::ERROR,
                        Severity::Warning => lsp::DiagnosticSeverity::WARNING,
                    }),
                    code: Some(lsp::NumberOrString::String(d.code.id())),
                    source: Some("bgl".to_string()),
                    message,
                    related_information: (!related.is_empty()).then_some(related),
                    ..lsp::Diagnostic::default()
                }
            })
            .collect()
    }

    /// What the element, component instance or parameter at `offset` is, in Markdown:
    /// its declaration, its bonds' causality, and its state equation.
    pub fn hover(&self, offset: usize) -> Option<String> {
        let a = self.session.analysis().ok()?;
        let g = &a.model.graph;
        let inside =
            |s: Span| s.file == self.file && s.start as usize <= offset && offset <= s.end as usize;
        // A flattened component's parts are declared in the library's file.
        let declaration = |s: Span| {
            let text = self.source(s.file).1;
            text.get(s.start as usize..s.end as usize)
                .unwrap_or("")
                .trim()
                .to_string()
        };
        // The name under the cursor, wherever it is written (`mass.p` is `mass`'s).
        let word = self.word_at(offset).map_or("", |(_, w)| w);
        let named = |n: &&crate::graph::Node| {
            n.name == word || word.rsplit_once('.').is_some_and(|(e, _)| n.name == e)
        };
        let node = g.nodes().map(|n| g.node(n)).find(|n| inside(n.name_span));
        if let Some(node) = node.or_else(|| g.nodes().map(|n| g.node(n)).find(named)) {
            let mut out = format!(
                "**{}** `{}`\n\n```bgl\n{}\n```\n",
                node.kind_name(),
                node.name,
                declaration(node.span)
            );
            let units: Vec<String> = [("effort", "e"), ("flow", "f")]
                .iter()
                .filter_map(|(what, var)| {
                    Some(format!("{what} in {}", a.units.of(&node.name, var)?))
                })
                .collect();
            if !units.is_empty() {
                out += &format!("\nunits: {}\n", units.join(", "));
            }
            let causality = crate::report::causality_text(a);
            let mentions = |line: &str| {
                let (head, _) = line.split_once("stroke").unwrap_or((line, ""));
                head.split(|c: char| c.is_whitespace() || c == ':')
                    .any(|w| w == node.name)
            };
            let lines: Vec<&str> = causality
                .lines()
                .filter(|l| {
                    (l.starts_with("bond ") && mentions(l))
                        || l.starts_with(&format!("storage {}:", node.name))
                })
                .collect();
            if !lines.is_empty() {
                out += &format!("\ncausality:\n```\n{}\n```\n", lines.join("\n"));
            }
            let equations = crate::report::equations_text(a, crate::equations::Style::Element);
            let state = format!("der({}.", node.name);
            if let Some(eq) = equations.lines().find(|l| l.starts_with(&state)) {
                out += &format!("\nstate equation:\n```bgl\n{eq}\n```\n");
            }
            return Some(out);
        }
        let parts: Vec<&str> = g
            .nodes()
            .map(|n| g.node(n))
            .filter(|n| {
                let of = |w: &str| !w.is_empty() && n.name.starts_with(&format!("{w}."));
                n.instance.is_some_and(inside)
                    || of(word)
                    || word
                        .rsplit_once('.')
                        .is_some_and(|(instance, _)| of(instance))
            })
            .map(|n| n.name.as_str())
            .collect();
        if !parts.is_empty() {
            return Some(format!(
                "a component instance: {} elements and junctions (`{}`)",
                parts.len(),
                parts.join("`, `")
            ));
        }
        let values = a.model.constant_values(&[]).ok()?;
        let parameter = a.model.parameters.iter().find(|p| p.name == word);
        parameter
            .or_else(|| a.model.parameters.iter().find(|p| inside(p.span)))
            .map(|p| {
                let unit = a
                    .units
                    .of(&p.name, "")
                    .map_or(String::new(), |u| format!(" {u}"));
                format!(
                    "parameter `{}` = {}{unit}{}",
                    p.name,
                    crate::symbolic::format_number(values[p.sym.0 as usize]),
                    p.doc
                        .as_deref()
                        .map_or(String::new(), |d| format!(" — {d}"))
                )
            })
    }

    /// The name at `offset` (letters, digits, `_` and `.`), and where it starts.
    fn word_at(&self, offset: usize) -> Option<(usize, &str)> {
        let text = self.text();
        let is_word = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
        let offset = offset.min(text.len());
        let start = text[..offset]
            .char_indices()
            .rev()
            .take_while(|(_, c)| is_word(*c))
            .last()
            .map_or(offset, |(i, _)| i);
        let end = text[offset..]
            .char_indices()
            .find(|(_, c)| !is_word(*c))
            .map_or(text.len(), |(i, _)| offset + i);
        (end > start).then(|| (start, &text[start..end]))
    }

    /// Where the name at `offset` is declared: an element, junction, parameter, table,
    /// output or state of this file (`mass.p` goes to `mass`), or a component type, here
    /// or in a library.
    pub fn definition(&self, offset: usize) -> Vec<Place> {
        let Some((_, word)) = self.word_at(offset) else {
            return Vec::new();
        };
        let Some(tree) = self.tree.as_ref().filter(|_| self.current) else {
            return Vec::new();
        };
        let here = |span: Span| Place {
            file: self.file,
            span,
        };
        let declared = |name: &str| -> Option<Span> {
            tree.models
                .iter()
                .chain(tree.components.iter().map(|(_, c)| c))
                .flat_map(|m| m.statements.iter())
                .flat_map(declared_names)
                .find(|(i, _)| i.name == name)
                .map(|(i, _)| i.span)
        };
        let element = word.rsplit_once('.').map(|(e, _)| e);
        if let Some(span) = declared(word).or_else(|| element.and_then(declared)) {
            return vec![here(span)];
        }
        // A component type: qualified, or its last part as an import leaves it.
        let matches =
            |qualified: &str| qualified == word || qualified.ends_with(&format!(".{word}"));
        let libraries = self.session.libraries().iter().map(|(f, t)| (*f, t));
        libraries
            .chain(std::iter::once((self.file, tree)))
            .flat_map(|(file, t)| {
                t.components
                    .iter()
                    .filter(|(q, _)| matches(q))
                    .map(move |(_, c)| Place {
                        file,
                        span: c.name.span,
                    })
            })
            .collect()
    }

    /// What may be typed at `offset`: after `name.`, that element's variables; else
    /// keywords, element and junction kinds, this file's names and the libraries'
    /// components.
    pub fn completion(&self, offset: usize) -> Vec<lsp::CompletionItem> {
        let item = |label: &str, kind: lsp::CompletionItemKind, detail: &str| lsp::CompletionItem {
            label: label.to_string(),
            kind: Some(kind),
            detail: (!detail.is_empty()).then(|| detail.to_string()),
            ..lsp::CompletionItem::default()
        };
        let typed = self.word_at(offset).map_or("", |(start, w)| {
            &w[..offset.saturating_sub(start).min(w.len())]
        });
        if let Some((element, _)) = typed.rsplit_once('.') {
            let kind = self.tree.as_ref().and_then(|t| {
                t.models
                    .iter()
                    .flat_map(|m| &m.statements)
                    .find_map(|s| match s {
                        Statement::Element(e) if e.name.name == element => Some(
                            e.type_name
                                .iter()
                                .map(|i| i.name.as_str())
                                .collect::<Vec<_>>()
                                .join("."),
                        ),
                        _ => None,
                    })
            });
            let mut variables = vec![("e", "effort"), ("f", "flow")];
            match kind.as_deref() {
                Some("I") => variables.push(("p", "momentum (the state)")),
                Some("C") => variables.push(("q", "displacement (the state)")),
                _ => {}
            }
            return variables
                .into_iter()
                .map(|(v, d)| item(v, lsp::CompletionItemKind::FIELD, d))
                .collect();
        }
        let mut items: Vec<lsp::CompletionItem> = KEYWORDS
            .iter()
            .map(|k| item(k, lsp::CompletionItemKind::KEYWORD, ""))
            .collect();
        items.extend(
            ElementKind::ALL
                .iter()
                .map(|k| item(k.name(), lsp::CompletionItemKind::CLASS, "element")),
        );
        items.push(item(
            "0",
            lsp::CompletionItemKind::CLASS,
            "junction: common effort",
        ));
        items.push(item(
            "1",
            lsp::CompletionItemKind::CLASS,
            "junction: common flow",
        ));
        if let Some(tree) = &self.tree {
            let names = tree
                .models
                .iter()
                .flat_map(|m| &m.statements)
                .flat_map(declared_names);
            items.extend(
                names.map(|(i, what)| item(&i.name, lsp::CompletionItemKind::VARIABLE, what)),
            );
            items.extend(
                tree.components
                    .iter()
                    .map(|(q, _)| item(q, lsp::CompletionItemKind::MODULE, "component")),
            );
        }
        for (_, t) in self.session.libraries() {
            items.extend(
                t.components
                    .iter()
                    .map(|(q, _)| item(q, lsp::CompletionItemKind::MODULE, "component")),
            );
        }
        items
    }

    /// The models and components of the file, each with its declarations.
    pub fn symbols(&self) -> Vec<lsp::DocumentSymbol> {
        let Some(tree) = self.tree.as_ref().filter(|_| self.current) else {
            return Vec::new();
        };
        let lines = self.lines();
        let range = |s: Span| lines.range(s.start as usize, s.end as usize);
        #[allow(deprecated)] // `deprecated` is a field the protocol keeps for old clients
        let symbol =
            |name: &str, detail: &str, kind, whole: Span, at: Span, children| lsp::DocumentSymbol {
                name: name.to_string(),
                detail: (!detail.is_empty()).then(|| detail.to_string()),
                kind,
                tags: None,
                deprecated: None,
                range: range(whole),
                selection_range: range(at),
                children,
            };
        let own = |m: &&ast::Model| m.span.file == self.file;
        tree.models
            .iter()
            .map(|m| (m, lsp::SymbolKind::CLASS, "model"))
            .chain(
                tree.components
                    .iter()
                    .map(|(_, c)| (c, lsp::SymbolKind::MODULE, "component")),
            )
            .filter(|(m, _, _)| own(m))
            .map(|(m, kind, what)| {
                let children = m
                    .statements
                    .iter()
                    .flat_map(declared_names)
                    .map(|(i, detail)| {
                        let kind = match detail {
                            "parameter" => lsp::SymbolKind::CONSTANT,
                            "table" => lsp::SymbolKind::ARRAY,
                            "output" | "input" | "state" => lsp::SymbolKind::VARIABLE,
                            _ => lsp::SymbolKind::OBJECT,
                        };
                        symbol(&i.name, detail, kind, i.span, i.span, None)
                    })
                    .collect();
                symbol(
                    &m.name.name,
                    what,
                    kind,
                    m.span,
                    m.name.span,
                    Some(children),
                )
            })
            .collect()
    }
}

const KEYWORDS: &[&str] = &[
    "model",
    "component",
    "package",
    "end",
    "import",
    "parameter",
    "Real",
    "bond",
    "port",
    "table",
    "output",
    "input",
    "state",
    "der",
    "stop",
    "when",
    "assert",
    "experiment",
    "if",
    "then",
    "else",
    "and",
    "or",
    "not",
    "time",
];

/// The names a statement declares, and what each is.
fn declared_names(s: &Statement) -> Vec<(&ast::Ident, &'static str)> {
    match s {
        Statement::Parameters(ps) => ps.iter().map(|p| (&p.name, "parameter")).collect(),
        Statement::Element(e) => vec![(&e.name, "element")],
        Statement::Junctions(j) => j.names.iter().map(|n| (n, "junction")).collect(),
        Statement::Table(t) => vec![(&t.name, "table")],
        Statement::Output(o) => vec![(&o.name, "output")],
        Statement::Input(o) => vec![(&o.name, "input")],
        Statement::State(s) => vec![(&s.name, "state")],
        Statement::Ports(p) => p.names.iter().map(|n| (n, "port")).collect(),
        _ => Vec::new(),
    }
}
