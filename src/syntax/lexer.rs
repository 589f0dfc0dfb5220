//! Tokens, produced by logos and fed to the lalrpop parser as an external lexer.

use logos::Logos;
use std::fmt;

#[derive(Logos, Clone, Copy, Debug, PartialEq)]
#[logos(skip r"[ \t\r\n\f]+")]
#[logos(skip(r"//[^\n]*", allow_greedy = true))]
#[logos(skip r"/\*([^*]|\*+[^*/])*\*+/")]
pub enum Token<'s> {
    #[token("model")]
    Model,
    #[token("end")]
    End,
    #[token("parameter")]
    Parameter,
    #[token("Real")]
    Real,
    #[token("bond")]
    Bond,
    #[token("experiment")]
    Experiment,
    #[token("component")]
    Component,
    #[token("package")]
    Package,
    #[token("port")]
    Port,
    #[token("import")]
    Import,
    #[token("table")]
    Table,
    #[token("output")]
    Output,
    #[token("input")]
    Input,
    #[token("state")]
    State,
    #[token("der")]
    Der,
    #[token("when")]
    When,
    #[token("assert")]
    Assert,
    #[token("if")]
    If,
    #[token("then")]
    Then,
    #[token("else")]
    Else,
    #[token("and")]
    And,
    #[token("or")]
    Or,
    #[token("not")]
    Not,

    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    Ident(&'s str),
    #[regex(r"[0-9]+(\.[0-9]*)?([eE][+-]?[0-9]+)?")]
    #[regex(r"\.[0-9]+([eE][+-]?[0-9]+)?")]
    Number(&'s str),
    #[regex(r#""[^"\n]*""#, |lex| { let s = lex.slice(); &s[1..s.len() - 1] })]
    Str(&'s str),

    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token(",")]
    Comma,
    #[token(";")]
    Semi,
    #[token(":")]
    Colon,
    #[token(".")]
    Dot,
    #[token("=")]
    Eq,
    #[token("->")]
    Arrow,
    #[token("+")]
    Plus,
    #[token("-")]
    Minus,
    #[token("*")]
    Star,
    #[token("/")]
    Slash,
    #[token("^")]
    Caret,
    #[token("[")]
    LBracket,
    #[token("]")]
    RBracket,
    #[token("<")]
    Lt,
    #[token("<=")]
    Le,
    #[token(">")]
    Gt,
    #[token(">=")]
    Ge,
    #[token("==")]
    EqEq,
    #[token("<>")]
    Ne,

    // Openings that never close; a longer complete match wins over these.
    #[token("/*")]
    UnclosedComment,
    #[regex(r#""[^"\n]*"#)]
    UnclosedString,
}

impl fmt::Display for Token<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Token::Ident(s) => write!(f, "identifier `{s}`"),
            Token::Number(s) => write!(f, "number `{s}`"),
            Token::Str(s) => write!(f, "string \"{s}\""),
            other => write!(f, "`{}`", token_text(other)),
        }
    }
}

fn token_text(t: &Token) -> &'static str {
    match t {
        Token::Model => "model",
        Token::End => "end",
        Token::Parameter => "parameter",
        Token::Real => "Real",
        Token::Bond => "bond",
        Token::Experiment => "experiment",
        Token::Component => "component",
        Token::Package => "package",
        Token::Port => "port",
        Token::Import => "import",
        Token::Table => "table",
        Token::Output => "output",
        Token::Input => "input",
        Token::State => "state",
        Token::Der => "der",
        Token::When => "when",
        Token::Assert => "assert",
        Token::If => "if",
        Token::Then => "then",
        Token::Else => "else",
        Token::And => "and",
        Token::Or => "or",
        Token::Not => "not",
        Token::LBracket => "[",
        Token::RBracket => "]",
        Token::Lt => "<",
        Token::Le => "<=",
        Token::Gt => ">",
        Token::Ge => ">=",
        Token::EqEq => "==",
        Token::Ne => "<>",
        Token::LParen => "(",
        Token::RParen => ")",
        Token::Comma => ",",
        Token::Semi => ";",
        Token::Colon => ":",
        Token::Dot => ".",
        Token::Eq => "=",
        Token::Arrow => "->",
        Token::Plus => "+",
        Token::Minus => "-",
        Token::Star => "*",
        Token::Slash => "/",
        Token::Caret => "^",
        Token::UnclosedComment => "/*",
        Token::UnclosedString => "\"",
        Token::Ident(_) | Token::Number(_) | Token::Str(_) => "",
    }
}

/// What the lexer could not read.
#[derive(Clone, Debug, PartialEq)]
pub enum LexErrorKind {
    InvalidCharacter,
    UnclosedComment,
    UnclosedString,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LexError {
    pub kind: LexErrorKind,
    pub start: usize,
    pub end: usize,
}

pub type Spanned<'s> = Result<(usize, Token<'s>, usize), LexError>;

/// The token stream the grammar reads.
pub fn lex(text: &str) -> impl Iterator<Item = Spanned<'_>> {
    let mut closed = false;
    Token::lexer(text)
        .spanned()
        .map_while(move |(token, range)| {
            // An unclosed comment swallows the rest of the file.
            if closed {
                return None;
            }
            closed = token == Ok(Token::UnclosedComment);
            let err = |kind| LexError {
                kind,
                start: range.start,
                end: range.end,
            };
            Some(match token {
                Ok(Token::UnclosedComment) => Err(LexError {
                    end: text.len(),
                    ..err(LexErrorKind::UnclosedComment)
                }),
                Ok(Token::UnclosedString) => Err(err(LexErrorKind::UnclosedString)),
                Ok(t) => Ok((range.start, t, range.end)),
                Err(()) => Err(err(LexErrorKind::InvalidCharacter)),
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tokens(text: &str) -> Vec<Token<'_>> {
        lex(text).map(|t| t.expect("lexes").1).collect()
    }

    #[test]
    fn numbers_with_exponents_and_fractions() {
        assert_eq!(
            tokens("1 2.5 1e-8 3.E+2 .5"),
            vec![
                Token::Number("1"),
                Token::Number("2.5"),
                Token::Number("1e-8"),
                Token::Number("3.E+2"),
                Token::Number(".5")
            ]
        );
    }

    #[test]
    fn comments_are_skipped() {
        assert_eq!(
            tokens("a // line\n /* block\n * more */ b"),
            vec![Token::Ident("a"), Token::Ident("b")]
        );
    }

    #[test]
    fn keywords_arrows_and_strings() {
        assert_eq!(
            tokens(r#"model bond a -> b "doc""#),
            vec![
                Token::Model,
                Token::Bond,
                Token::Ident("a"),
                Token::Arrow,
                Token::Ident("b"),
                Token::Str("doc")
            ]
        );
    }

    #[test]
    fn unclosed_comment_and_bad_character_are_errors() {
        let errs: Vec<_> = lex("a /* never").filter_map(|t| t.err()).collect();
        assert_eq!(errs[0].kind, LexErrorKind::UnclosedComment);
        let errs: Vec<_> = lex("a $ b").filter_map(|t| t.err()).collect();
        assert_eq!(errs[0].kind, LexErrorKind::InvalidCharacter);
        assert_eq!((errs[0].start, errs[0].end), (2, 3));
    }
}
