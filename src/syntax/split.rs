//! Where a large file can be read on two threads: between two statements of a model or
//! component near the middle of the text, so that one thread reads the file without the
//! statements from there to the body's `end`, and the other reads those statements alone
//! (the grammar's `Declarations`).
//!
//! The place is a guess from the text's lines, not from a reading of it: after a line
//! that ends in `;` and has no `/` or `"` (so that the `;` is no comment's or string's),
//! up to the next line that starts with `end`. A guess inside a block comment, a string,
//! brackets or another block leaves one of the two readings with an error (a comment or
//! bracket never closed, an `end` or a model among statements), and the caller then
//! reads the file whole; two clean readings are the file's own.

use std::ops::Range;

/// A file's halves, as byte ranges of its text.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// The statements of the second half: from just after a statement's `;` to the
    /// start of the `end` of its body.
    pub statements: Range<usize>,
}

impl Split {
    /// The text the first thread reads: all but the second half's statements.
    pub fn rest(&self, len: usize) -> [Range<usize>; 2] {
        [0..self.statements.start, self.statements.end..len]
    }
}

/// The halves of `text`, or None where its lines offer none.
pub fn halves(text: &str) -> Option<Split> {
    let middle = text.len() / 2;
    let from = text.get(middle..).and_then(|rest| rest.find('\n'))? + middle + 1;
    // Each line after the middle, with its start.
    let lines = text[from..].split_inclusive('\n').scan(from, |at, line| {
        let start = *at;
        *at += line.len();
        Some((start, line))
    });
    let mut cut = None;
    for (start, line) in lines {
        let code = line.trim();
        if cut.is_none() {
            if code.ends_with(';') && !code.starts_with("end") && !code.contains(['/', '"']) {
                cut = Some(start + line.len());
            }
        } else if code
            .strip_prefix("end")
            .is_some_and(|r| r.starts_with([' ', '\t']))
        {
            let end = start + line.len() - line.trim_start().len();
            return Some(Split {
                statements: cut?..end,
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cut is after the first plain statement past the middle, up to its body's end.
    #[test]
    fn a_body_is_cut_after_a_plain_statement_past_the_middle() {
        let text = "model M\n  I a(I = 1);\n  I b(I = 2);\n  I c(I = 3); // c\n  \
                    I d(I = 4);\n  I e(I = 5);\nend M;\n";
        let split = halves(text).expect("a split");
        let second = &text[split.statements.clone()];
        assert_eq!(second.trim(), "I e(I = 5);", "{second:?}");
        assert!(text[split.statements.end..].starts_with("end M;"));
    }

    /// Without a plain statement past the middle, or an `end` after it, nothing is cut.
    #[test]
    fn what_cannot_be_cut_is_read_whole() {
        assert_eq!(
            halves("model M\n  I a(I = 1);\n  I b(I = 2); // b\nend M;"),
            None
        );
        assert_eq!(
            halves("model M\n  I a(I = 1);\n  I b(I = 1);\n  I c(I = 1);\n"),
            None
        );
    }
}
