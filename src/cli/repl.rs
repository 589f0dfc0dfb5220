//! `bgl repl`: the REPL of [`crate::repl`] on a terminal (line editing, history, tab
//! completion), or over standard input as a script with plain output.

use super::{cancel_flag, while_running, Outcome};
use crate::repl::Repl;
use crate::Session;
use rustyline::completion::{Completer, Pair};
use rustyline::error::ReadlineError;
use std::io::{BufRead, IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::Ordering;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A model file to load first
    file: Option<PathBuf>,
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    let mut repl = Repl::new(std::mem::take(session));
    repl.cancel = cancel_flag();
    let terminal = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    repl.color = terminal;
    if let Some(f) = &args.file {
        show(&repl.load(f).text);
    }
    if terminal {
        interactive(&mut repl)
    } else {
        script(&mut repl)
    }
}

/// One line through the REPL, as a run that Ctrl-C stops without ending the session.
fn answer(repl: &mut Repl, line: &str) -> bool {
    let reply = while_running(|| repl.line(line));
    cancel_flag().store(false, Ordering::SeqCst);
    show(&reply.text);
    reply.quit
}

fn show(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}

/// Commands from standard input, one a line; the replies on standard output. The exit
/// code says whether any reply was an error (1 a model error, 2 a usage error alone), so
/// that a script that went wrong fails.
fn script(repl: &mut Repl) -> Outcome {
    for line in std::io::stdin().lock().lines() {
        let Ok(line) = line else { break };
        if answer(repl, &line) {
            return failure(repl);
        }
    }
    show(&repl.finish().text);
    failure(repl)
}

fn failure(repl: &Repl) -> Outcome {
    match repl.failure() {
        None => Outcome::Ok,
        Some(crate::diagnostics::Category::Usage) => Outcome::UsageError,
        Some(_) => Outcome::ModelError,
    }
}

/// Completion from the names the REPL knows when the line is read.
struct Names(Vec<String>);

impl Completer for Names {
    type Candidate = Pair;
    fn complete(
        &self,
        line: &str,
        pos: usize,
        _: &rustyline::Context<'_>,
    ) -> rustyline::Result<(usize, Vec<Pair>)> {
        let (start, found) = crate::repl::completions(line, pos, &self.0);
        let pairs = found
            .into_iter()
            .map(|c| Pair {
                display: c.clone(),
                replacement: c,
            })
            .collect();
        Ok((start, pairs))
    }
}

impl rustyline::hint::Hinter for Names {
    type Hint = String;
}
impl rustyline::highlight::Highlighter for Names {}
impl rustyline::validate::Validator for Names {}
impl rustyline::Helper for Names {}

fn history_file() -> Option<PathBuf> {
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".bgl_history"))
}

fn interactive(repl: &mut Repl) -> Outcome {
    let Ok(mut editor) = rustyline::Editor::<Names, rustyline::history::DefaultHistory>::new()
    else {
        return script(repl);
    };
    editor.set_helper(Some(Names(Vec::new())));
    let history = history_file();
    if let Some(h) = &history {
        let _ = editor.load_history(h);
    }
    println!(
        "bgl {}: `:help` lists the commands, Ctrl-D leaves",
        env!("CARGO_PKG_VERSION")
    );
    loop {
        if let Some(h) = editor.helper_mut() {
            h.0 = repl.session().names();
        }
        match editor.readline(repl.prompt()) {
            Ok(line) => {
                if !line.trim().is_empty() {
                    let _ = editor.add_history_entry(line.as_str());
                }
                if answer(repl, &line) {
                    break;
                }
            }
            // Ctrl-C at the prompt drops what was typed, and a declaration under way;
            // Ctrl-D leaves.
            Err(ReadlineError::Interrupted) => {
                repl.clear_pending();
                continue;
            }
            Err(_) => break,
        }
    }
    if let Some(h) = &history {
        let _ = editor.save_history(h);
    }
    Outcome::Ok
}
