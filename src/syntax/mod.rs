//! Text to syntax tree: a logos lexer feeding the lalrpop grammar `grammar/bgl.lalrpop`.

pub mod ast;
pub mod lexer;
pub mod print;
mod split;

use crate::diagnostics::{code, Diagnostic};
use crate::source::{FileId, Sources, Span};
use ast::{BinOp, Expr, ExprKind, JunctionKind};
use lalrpop_util::{ErrorRecovery, ParseError};
use lexer::{LexError, LexErrorKind, Token};
use std::ops::Range;

lalrpop_util::lalrpop_mod!(
    #[allow(clippy::all, clippy::pedantic, unused_parens)]
    grammar,
    "/bgl.rs"
);

/// Parses one file; reports every syntax error it can recover from.
pub fn parse_file(sources: &Sources, file: FileId) -> crate::diagnostics::Result<ast::File> {
    parse_file_from(sources, file, SPLIT_FROM)
}

/// Files from this many bytes on are read on two threads (a 1,000-mass chain is 190 KB).
const SPLIT_FROM: usize = 32 << 10;

/// [`parse_file`], reading a file of `split_from` bytes or more on two threads: the first
/// the file without the statements of a body's second half, the second those statements.
/// Only a file that both read without a diagnostic is taken so; any other is read again
/// whole, so that its diagnostics are those of one reading.
fn parse_file_from(
    sources: &Sources,
    file: FileId,
    split_from: usize,
) -> crate::diagnostics::Result<ast::File> {
    let text = &sources.get(file).text;
    if text.len() >= split_from {
        if let Some(tree) = split::halves(text).and_then(|s| parse_halves(sources, file, &s)) {
            return Ok(tree);
        }
    }
    parse(
        sources,
        file,
        std::iter::once(0..text.len()),
        |diags, tokens| grammar::FileParser::new().parse(file, text, diags, tokens),
    )
}

/// The file read in the two halves of `split`, or None if either has a diagnostic (or
/// the second thread cannot be had).
fn parse_halves(sources: &Sources, file: FileId, split: &split::Split) -> Option<ast::File> {
    let text = &sources.get(file).text;
    let (rest, statements) = std::thread::scope(|scope| {
        let second = std::thread::Builder::new()
            .stack_size(8 << 20)
            .spawn_scoped(scope, || {
                parse(
                    sources,
                    file,
                    std::iter::once(split.statements.clone()),
                    |diags, tokens| {
                        grammar::DeclarationsParser::new().parse(file, text, diags, tokens)
                    },
                )
                .ok()
            })
            .ok()?;
        let rest = parse(
            sources,
            file,
            split.rest(text.len()).into_iter(),
            |diags, tokens| grammar::FileParser::new().parse(file, text, diags, tokens),
        );
        Some((rest.ok()?, second.join().ok()??))
    })?;
    // The statements belong to the body that the `end` after them closes.
    let end = split.statements.end;
    let mut tree = rest;
    let body = tree
        .models
        .iter_mut()
        .chain(tree.components.iter_mut().map(|(_, c)| c))
        .find(|m| (m.span.start as usize..m.span.end as usize).contains(&end))?;
    body.statements.extend(statements);
    Some(tree)
}

/// Parses a lone expression (the REPL and tests use it).
pub fn parse_expr(sources: &Sources, file: FileId) -> crate::diagnostics::Result<Expr> {
    let text = &sources.get(file).text;
    parse(
        sources,
        file,
        std::iter::once(0..text.len()),
        |diags, tokens| grammar::ExprParser::new().parse(file, text, diags, tokens),
    )
}

/// Parses declarations on their own (`R r2(R = 5); bond v -> r2;`), as a session adds
/// them to the loaded model.
pub fn parse_declarations(
    sources: &Sources,
    file: FileId,
) -> crate::diagnostics::Result<Vec<ast::Statement>> {
    let text = &sources.get(file).text;
    parse(
        sources,
        file,
        std::iter::once(0..text.len()),
        |diags, tokens| grammar::DeclarationsParser::new().parse(file, text, diags, tokens),
    )
}

type Tokens<'t, 's> = &'t mut dyn Iterator<Item = Result<(usize, Token<'s>, usize), LexError>>;

/// Lexes `file` as one of the grammar's parsers takes its tokens (streamed: a large
/// file's tokens are never all held at once); every lexical and syntax error it recovers
/// from is reported.
/// Only the tokens of `ranges` of the text are read, at their places in the file.
fn parse<'s, T>(
    sources: &'s Sources,
    file: FileId,
    ranges: impl Iterator<Item = Range<usize>>,
    run: impl FnOnce(&mut Vec<Diagnostic>, Tokens<'_, 's>) -> Result<T, GrammarError<'s>>,
) -> crate::diagnostics::Result<T> {
    let text = &sources.get(file).text;
    let mut diags = Vec::new();
    let mut lexical = Vec::new();
    // Expressions are trees that every stage walks recursively: a statement with more
    // operators than a tree may be deep is cut off here, before its tree is built.
    let (mut operators, mut parentheses) = (0, 0usize);
    let mut too_deep = None;
    let mut tokens = ranges
        .flat_map(|range| {
            let at = range.start;
            lexer::lex(&text[range]).map(move |t| match t {
                Ok((l, t, r)) => Ok((at + l, t, at + r)),
                Err(e) => Err(LexError {
                    start: at + e.start,
                    end: at + e.end,
                    ..e
                }),
            })
        })
        .filter_map(|t| match t {
            Ok(t) => Some(Ok(t)),
            Err(e) => {
                lexical.push(lex_diagnostic(file, &e));
                None
            }
        })
        .map_while(|t| {
            if let Ok((l, token, r)) = &t {
                // A statement's parts (`I m1(I = 1), m2(I = 2);`) are counted apart.
                match token {
                    Token::Semi => (operators, parentheses) = (0, 0),
                    Token::Comma if parentheses == 0 => operators = 0,
                    Token::RParen => parentheses = parentheses.saturating_sub(1),
                    t if nests(t) => {
                        operators += 1;
                        parentheses += usize::from(*t == Token::LParen);
                    }
                    _ => {}
                }
                if operators > MAX_DEPTH {
                    too_deep = Some(deep_diagnostic(Span::new(file, *l, *r)));
                    return None;
                }
            }
            Some(t)
        })
        .fuse();
    let parsed = run(&mut diags, &mut tokens);
    // A parser that gave up early leaves the rest unlexed: its lexical errors count too.
    tokens.for_each(drop);
    if let Some(d) = too_deep {
        lexical.push(d);
        return Err(lexical);
    }
    diags.append(&mut lexical);
    match parsed {
        Ok(v) if diags.is_empty() => return Ok(v),
        Ok(_) => {}
        Err(e) => diags.push(parse_diagnostic(file, e, text)),
    }
    // Lexical errors were found first: report everything in the order of the text.
    diags.sort_by_key(|d| d.labels.iter().find(|l| l.primary).map(|l| l.span.start));
    Err(diags)
}

/// The most operators, calls and `if`s one expression may have: the deepest tree it can
/// make, which every stage (and a front end on a thread with an ordinary stack, as
/// Python's) walks without running out of stack.
pub const MAX_DEPTH: usize = 4000;

/// The tokens that can put one more level into an expression's tree.
fn nests(t: &Token) -> bool {
    matches!(
        t,
        Token::Plus
            | Token::Minus
            | Token::Star
            | Token::Slash
            | Token::Caret
            | Token::Lt
            | Token::Le
            | Token::Gt
            | Token::Ge
            | Token::EqEq
            | Token::Ne
            | Token::And
            | Token::Or
            | Token::Not
            | Token::If
            | Token::LParen
    )
}

fn deep_diagnostic(at: Span) -> Diagnostic {
    Diagnostic::error(
        code::SYNTAX,
        format!("this expression has more than {MAX_DEPTH} operators, calls and parentheses"),
    )
    .primary(at, "the file is read up to here")
    .help("split the expression: give parts of it names with `parameter`, `output` or `input`")
}

fn lex_diagnostic(file: FileId, e: &LexError) -> Diagnostic {
    let span = Span::new(file, e.start, e.end);
    match e.kind {
        LexErrorKind::InvalidCharacter => Diagnostic::error(
            code::INVALID_CHARACTER,
            "invalid character",
        )
        .primary(span, "this character is not part of the language")
        .help("names are letters, digits and `_`; operators are + - * / ^ = -> and ( ) , ; : ."),
        LexErrorKind::UnclosedComment => {
            Diagnostic::error(code::UNTERMINATED, "unterminated block comment")
                .primary(
                    Span::new(file, e.start, e.start + 2),
                    "this comment is never closed",
                )
                .help("close it with `*/`")
        }
        LexErrorKind::UnclosedString => {
            Diagnostic::error(code::UNTERMINATED, "unterminated string")
                .primary(span, "this string has no closing quote on its line")
                .help("close it with `\"`")
        }
    }
}

type GrammarError<'s> = ParseError<usize, Token<'s>, LexError>;

fn parse_diagnostic(file: FileId, e: GrammarError<'_>, text: &str) -> Diagnostic {
    let len = text.len();
    let last_char_start = text.char_indices().last().map_or(0, |(i, _)| i);
    match e {
        ParseError::InvalidToken { location } => {
            Diagnostic::error(code::INVALID_CHARACTER, "invalid token")
                .primary(Span::new(file, location, location + 1), "not understood")
        }
        ParseError::UnrecognizedEof { expected, .. } => {
            // The last character, whole (it may take several bytes).
            let at = Span::new(file, last_char_start, len);
            Diagnostic::error(code::UNEXPECTED_EOF, "unexpected end of file")
                .primary(at, "the file ends here")
                .help(format!("expected {}", expected_list(&expected)))
        }
        ParseError::UnrecognizedToken {
            token: (l, t, r),
            expected,
        } => match (
            habit(file, text, l, &t, r),
            missing_semicolon(text, l, &expected),
        ) {
            (Some(d), _) => d,
            (None, Some((start, end))) => Diagnostic::error(code::SYNTAX, "missing `;`")
                .primary(Span::new(file, start, end), "a `;` is missing after this")
                .secondary(Span::new(file, l, r), format!("{t} comes next"))
                .help(statement_help(&expected)),
            (None, None) => Diagnostic::error(code::SYNTAX, format!("unexpected {t}"))
                .primary(
                    Span::new(file, l, r),
                    format!("expected {}", expected_list(&expected)),
                )
                .help(statement_help(&expected)),
        },
        ParseError::ExtraToken { token: (l, t, r) } => {
            Diagnostic::error(code::SYNTAX, format!("unexpected {t}"))
                .primary(Span::new(file, l, r), "nothing more was expected here")
        }
        ParseError::User { error } => lex_diagnostic(file, &error),
    }
}

/// Operators are listed as one entry: after an operand, nearly all of them may follow.
const OPERATORS: [&str; 13] = [
    "+", "-", "*", "/", "^", "<", "<=", ">", ">=", "==", "<>", "and", "or",
];

fn expected_list(expected: &[String]) -> String {
    let operators = expected
        .iter()
        .filter(|e| OPERATORS.contains(&e.trim_matches('"')))
        .count();
    let group = operators >= 3;
    let mut names: Vec<String> = expected
        .iter()
        .filter(|e| !(group && OPERATORS.contains(&e.trim_matches('"'))))
        .map(|e| match e.as_str() {
            "ident" => "a name".to_string(),
            "num" => "a number".to_string(),
            "string" => "a string".to_string(),
            quoted => format!("`{}`", quoted.trim_matches('"')),
        })
        .collect();
    names.sort();
    names.dedup();
    if group {
        names.push("an operator".to_string());
    }
    match names.len() {
        0 => "nothing".to_string(),
        1 => names.remove(0),
        _ => {
            let last = names.pop().unwrap_or_default();
            format!("one of {} or {last}", names.join(", "))
        }
    }
}

/// Where a `;` was expected and the unexpected token starts a new line: the last
/// token of the line before (as the lexer sees it, so comments and strings are what they
/// are), where the `;` belongs, as a byte range.
fn missing_semicolon(text: &str, at: usize, expected: &[String]) -> Option<(usize, usize)> {
    if !expected.iter().any(|e| e == "\";\"") {
        return None;
    }
    let before = text.get(..at)?;
    let code = before.trim_end();
    if !before[code.len()..].contains('\n') {
        return None;
    }
    let line_start = code.rfind('\n').map_or(0, |i| i + 1);
    let (start, _, end) = lexer::lex(&before[line_start..])
        .filter_map(Result::ok)
        .last()?;
    Some((line_start + start, line_start + end))
}

/// What a user writing by habit meant, when the unexpected token `t` at `l..r` says so in
/// the statement it ends: two directions in one `port` statement, Modelica's `equation`
/// heading, or a `Real` bound to a formula as Modelica binds a variable.
fn habit(file: FileId, text: &str, l: usize, t: &Token, r: usize) -> Option<Diagnostic> {
    let from = statement_start(text, l)?;
    let tokens: Vec<(usize, Token, usize)> = lexer::lex(&text[from..l])
        .filter_map(Result::ok)
        .map(|(a, t, b)| (from + a, t, from + b))
        .collect();
    let kinds: Vec<&Token> = tokens.iter().map(|(_, t, _)| t).collect();
    let port = kinds.iter().rposition(|t| matches!(t, Token::Port));
    if let Some(port) = port.map(|p| &kinds[p + 1..]) {
        let mixed = matches!(port, [.., Token::Comma, Token::Ident("in" | "out")])
            && port
                .iter()
                .all(|t| matches!(t, Token::Comma | Token::Ident(_)));
        if mixed {
            return Some(
                Diagnostic::error(
                    code::SYNTAX,
                    "one `port` statement declares ports of one direction",
                )
                .primary(
                    Span::new(file, l, r),
                    format!("{t} follows a second direction"),
                )
                .help("give each direction its own statement: `port in a; port out b;`"),
            );
        }
    }
    // A section heading stands first in its statement, or after the model's name and text.
    let section = match tokens.as_slice() {
        [.., (_, Token::Str(_) | Token::Ident(_), _), (a, Token::Ident(w @ ("equation" | "algorithm")), b)]
        | [(a, Token::Ident(w @ ("equation" | "algorithm")), b)] => Some((*a, *w, *b)),
        _ => None,
    };
    if let Some((a, word, b)) = section {
        return Some(
            Diagnostic::error(code::SYNTAX, format!("bgl has no `{word}` section"))
                .primary(Span::new(file, a, b), "a Modelica section keyword")
                .help("leave it out: a model's statements (`der(x) = …;`, `output Real y = …;`) may come in any order"),
        );
    }
    let bound = match kinds.as_slice() {
        [.., Token::Parameter | Token::Output | Token::Input, Token::Real, Token::Ident(_)] => None,
        [.., Token::Real, Token::Ident(x)] if *t == Token::Eq => Some(x),
        _ => None,
    };
    bound.map(|x| {
        Diagnostic::error(
            code::SYNTAX,
            format!("a `Real` declared this way is a state, given by `der({x}) = …;`"),
        )
        .primary(Span::new(file, l, r), "not a state's declaration")
        .help(format!(
            "a value given by a formula is `output Real {x} = …;`; a constant is `parameter Real {x} = …;`"
        ))
    })
}

/// Where the statement around `at` starts: after the last `;` before it, looking back no
/// further than a long statement's length, so that a file of many errors is not lexed
/// from its start for each.
fn statement_start(text: &str, at: usize) -> Option<usize> {
    let before = text.get(..at)?;
    let mut from = at.saturating_sub(4096);
    while !before.is_char_boundary(from) {
        from += 1;
    }
    Some(before[from..].rfind(';').map_or(from, |i| from + i + 1))
}

fn statement_help(expected: &[String]) -> String {
    if expected.iter().any(|e| e == "\";\"") {
        "a statement ends with `;`".to_string()
    } else {
        "see docs/language.md for the statements a model may contain".to_string()
    }
}

// Helpers called from grammar actions.

pub(crate) fn recovered(
    file: FileId,
    text: &str,
    e: ErrorRecovery<usize, Token<'_>, LexError>,
    diags: &mut Vec<Diagnostic>,
) -> Span {
    let d = parse_diagnostic(file, e.error, text);
    let mut span = d.labels.first().map(|l| l.span).unwrap_or_default();
    if let Some((_, _, r)) = e.dropped_tokens.last() {
        span = span.to(Span::new(file, *r, *r));
    }
    diags.push(d);
    span
}

/// A word the grammar reads as a name where only `keyword` may stand (`stop when`,
/// `annotation(experiment …`): another is an error, `follows` being what came after it.
pub(crate) fn soft_keyword(
    word: &ast::Ident,
    keyword: &str,
    follows: &str,
    help: &str,
    diags: &mut Vec<Diagnostic>,
) {
    if word.name != keyword {
        diags.push(
            Diagnostic::error(code::SYNTAX, format!("unexpected `{}{follows}`", word.name))
                .primary(word.span, format!("expected `{keyword}`"))
                .help(help),
        );
    }
}

/// Text-valued modifiers (`(x = "m", y = "N")`), each named one of `allowed`; another
/// name is an error.
pub(crate) fn modifiers(
    given: Option<Vec<(ast::Ident, ast::Doc)>>,
    allowed: &[&str],
    diags: &mut Vec<Diagnostic>,
) -> Vec<(ast::Ident, ast::Doc)> {
    let mut kept = Vec::new();
    for (name, text) in given.unwrap_or_default() {
        if allowed.contains(&name.name.as_str()) {
            kept.push((name, text));
        } else {
            let list = allowed.iter().map(|a| format!("`{a}`")).collect::<Vec<_>>();
            diags.push(
                Diagnostic::error(
                    code::UNKNOWN_ARGUMENT,
                    format!("`{}` is not a modifier here", name.name),
                )
                .primary(name.span, "unknown modifier")
                .help(format!("the modifiers here are {}", list.join(" and "))),
            );
        }
    }
    kept
}

/// `(unit = "kg")` on a parameter, an output or an input.
pub(crate) fn unit_modifier(
    given: Option<Vec<(ast::Ident, ast::Doc)>>,
    diags: &mut Vec<Diagnostic>,
) -> Option<ast::Doc> {
    modifiers(given, &["unit"], diags).pop().map(|(_, d)| d)
}

pub(crate) fn binary(op: BinOp, a: Expr, b: Expr, span: Span) -> Expr {
    Expr {
        kind: ExprKind::Binary(op, Box::new(a), Box::new(b)),
        span,
    }
}

pub(crate) fn number(text: &str, span: Span, diags: &mut Vec<Diagnostic>) -> f64 {
    match text.parse::<f64>() {
        // A literal that is not zero must not become zero (`1e-400`) or infinite.
        Ok(v) if v.is_finite() && (v != 0.0 || zero_literal(text)) => v,
        _ => {
            diags.push(
                Diagnostic::error(code::SYNTAX, format!("`{text}` is out of range"))
                    .primary(span, "not representable as a 64-bit float")
                    .help("numbers must lie between about 5e-324 and 1.8e308 in size, or be 0"),
            );
            0.0
        }
    }
}

/// Whether a literal's digits before any exponent are all zero (`0`, `0.0`, `0e5`).
fn zero_literal(text: &str) -> bool {
    text.split(['e', 'E'])
        .next()
        .is_some_and(|m| m.bytes().all(|b| b == b'0' || b == b'.'))
}

pub(crate) fn junction_kind(text: &str, span: Span, diags: &mut Vec<Diagnostic>) -> JunctionKind {
    match text {
        "0" => JunctionKind::Zero,
        "1" => JunctionKind::One,
        other => {
            diags.push(
                Diagnostic::error(
                    code::BAD_JUNCTION_KIND,
                    format!("`{other}` is not a junction kind"),
                )
                .primary(span, "expected `0` or `1`")
                .help(
                    "`0 name;` declares a common-effort junction, `1 name;` a common-flow junction",
                ),
            );
            JunctionKind::Zero
        }
    }
}

pub(crate) fn bond_number(text: &str, span: Span, diags: &mut Vec<Diagnostic>) -> (u32, Span) {
    match text.parse::<u32>() {
        Ok(n) if n > 0 => (n, span),
        _ => {
            diags.push(
                Diagnostic::error(code::BAD_BOND_NUMBER, format!("`{text}` is not a bond number"))
                    .primary(span, "expected a whole number from 1 up")
                    .help("write `bond 5: a -> b;`, or leave the number out to count on from the bond before"),
            );
            (0, span)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{missing_semicolon, parse_file_from, parse_halves, split};
    use crate::source::Sources;

    /// The guess of where to cut, tried at every line near the middle of a chain into
    /// which something is put that a cut must not go through: a block comment, a table
    /// over lines, a statement in a line comment, a second model or a component, a
    /// package, a string with `;` and `end` in it, and errors in either half. The file
    /// reads as it reads whole, tree or diagnostics.
    #[test]
    fn a_cut_through_what_is_not_a_statement_is_read_whole() {
        let chain = crate::generate::chain(40);
        let lines: Vec<&str> = chain.lines().collect();
        let snippets = [
            "  /*\n  I x(I = 1);\n  end Chain40;\n  */",
            "  table t = [0, 1;\n  1, 2;\n  2, 3];",
            "  // I y(I = 1);\n  I z(I = 2); // end",
            "end Chain40;\ncomponent K\n  port a;\n  I k(I = 1);\n  bond a -> k;\nend K;\nmodel Chain40",
            "end Chain40;\npackage P\n  component Q\n  port a;\n  I q(I = 1);\n  bond a -> q;\n  end Q;\nend P;\nmodel Chain40",
            "  I w(I = 1) \"a; \n  end\";",
            "  I v(I = ;",
            "  end Chain40;",
        ];
        let mut sources = Sources::new();
        // Cuts outside and through a snippet, read whole again and read in halves.
        let mut counts = [[0; 2]; 2];
        for snippet in snippets {
            // Every line that starts within a tenth of the text's middle.
            let offset = |at: usize| lines[..at].iter().map(|l| l.len() + 1).sum::<usize>();
            let near = |at: &usize| offset(*at).abs_diff(chain.len() / 2) < chain.len() / 10;
            for at in (0..lines.len()).filter(near) {
                let mut text = lines[..at].join("\n");
                text.push('\n');
                text.push_str(snippet);
                text.push('\n');
                text.push_str(&lines[at..].join("\n"));
                let file = sources.add(format!("at{at}.bgl"), text.as_str());
                let whole = parse_file_from(&sources, file, usize::MAX);
                let halves = parse_file_from(&sources, file, 0);
                assert_eq!(
                    format!("{halves:?}"),
                    format!("{whole:?}"),
                    "{snippet} at line {at}"
                );
                if let Some(s) = split::halves(&text) {
                    let cut_through = s.statements.start
                        <= text.find(snippet).unwrap_or(0) + snippet.len()
                        && s.statements.start > text.find(snippet).unwrap_or(0);
                    let read = parse_halves(&sources, file, &s).is_some();
                    counts[usize::from(cut_through)][usize::from(read)] += 1;
                }
            }
        }
        // Both ways were taken: cuts read in halves, and cuts through a snippet read
        // whole again (a cut inside the component reads in halves, rightly).
        assert!(counts[0][1] > 0 && counts[1][0] > 0, "{counts:?}");
    }

    /// Random damage near the middle of a chain, where the cut falls (comments opened or
    /// closed, quotes, brackets, `end`s, blocks, multi-byte characters): the file reads
    /// in halves as it reads whole. 30,000 cases found nothing when this was written; a
    /// few hundred keep it so.
    #[test]
    fn a_damaged_file_reads_in_halves_as_it_reads_whole() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let chain = crate::generate::chain(20);
        let pieces = [
            "/*",
            "*/",
            "\"",
            ";",
            "end Chain20;",
            "model X",
            "component Y",
            "(",
            ")",
            "[",
            "]",
            "//",
            "end",
            "\n",
            "package P",
            "end P;",
            "I q(I = 1);",
            "bond a -> b;",
            "é",
            "\r\n",
        ];
        let mut sources = Sources::new();
        for case in 0..300 {
            let mut text = chain.clone();
            for _ in 0..rng.random_range(1..4) {
                let n = text.len();
                let mut at = if rng.random_bool(0.7) {
                    rng.random_range(n * 2 / 5..n * 3 / 5)
                } else {
                    rng.random_range(0..n)
                };
                while !text.is_char_boundary(at) {
                    at -= 1;
                }
                text.insert_str(at, pieces[rng.random_range(0..pieces.len())]);
            }
            let file = sources.add(format!("case{case}.bgl"), text.as_str());
            let whole = parse_file_from(&sources, file, usize::MAX);
            let halves = parse_file_from(&sources, file, 0);
            assert_eq!(
                format!("{halves:?}"),
                format!("{whole:?}"),
                "case {case}:\n{text}"
            );
        }
    }

    /// Every file of the project (examples, the standard library, the test models, the
    /// bad ones among them) and a generated chain read the same in two halves as whole:
    /// the same tree where both read cleanly, the same diagnostics (of one reading)
    /// where they do not.
    #[test]
    fn a_file_read_in_halves_is_the_file_read_whole() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut texts = vec![("chain.bgl".to_string(), crate::generate::chain(30))];
        let mut folders = vec![
            root.join("examples"),
            root.join("stdlib"),
            root.join("tests/data"),
        ];
        while let Some(folder) = folders.pop() {
            for entry in std::fs::read_dir(&folder).expect("a folder").flatten() {
                let path = entry.path();
                if path.is_dir() {
                    folders.push(path);
                } else if path.extension().is_some_and(|e| e == "bgl") {
                    let text = std::fs::read_to_string(&path).expect("a model");
                    texts.push((path.display().to_string(), text));
                }
            }
        }
        let mut split_cleanly = 0;
        for (name, text) in &texts {
            let mut sources = Sources::new();
            let file = sources.add(name.as_str(), text.as_str());
            let whole = parse_file_from(&sources, file, usize::MAX);
            let halves = parse_file_from(&sources, file, 0);
            assert_eq!(format!("{halves:?}"), format!("{whole:?}"), "{name}");
            if let (Some(s), Ok(whole)) = (split::halves(text), &whole) {
                let tree = parse_halves(&sources, file, &s).expect("both halves read");
                assert_eq!(&tree, whole, "{name}");
                split_cleanly += 1;
            }
        }
        assert!(
            split_cleanly > 20,
            "only {split_cleanly} files were read in halves"
        );
    }

    /// The `;` belongs after the line's last token, whatever comments follow it (and a
    /// `//` inside a block comment or a string is neither).
    #[test]
    fn a_missing_semicolon_is_placed_after_the_last_token_of_its_line() {
        let expected = ["\";\"".to_string()];
        for line in [
            "C c(C = 1)",
            "C c(C = 1) // the \"tank\"",
            "C c(C = 1) /* a // tank */ // more",
        ] {
            let text = format!("model M\n  {line}\n  R r(R = 2);\n");
            let at = text.find("  R").map(|i| i + 2).expect("next line");
            let close = text.find(')').expect("a `)`");
            assert_eq!(
                missing_semicolon(&text, at, &expected),
                Some((close, close + 1)),
                "{line}"
            );
        }
        // On the same line, or where no `;` would do, it is not this error.
        let text = "C c(C = 1) R r(R = 2);";
        assert_eq!(missing_semicolon(text, 11, &expected), None);
        assert_eq!(missing_semicolon("a\nb", 2, &[]), None);
    }
}
