//! The protocol's framing on standard input and output (`Content-Length: N`, a blank line,
//! N bytes of JSON), read and written on threads of their own as lsp-server's are, but a
//! malformed message does not end the server: JSON-RPC's error for it (id `null`) is sent
//! and the next message read. A body's length is bounded, so a bad header asks for no
//! memory it names.

use lsp_server::{Connection, Message};
use std::io::{self, BufRead, Read, Write};
use std::thread::JoinHandle;

/// The longest message body read; a whole model's text is far less.
pub const MAX_BODY: usize = 64 << 20;

/// A connection to the editor on standard input and output, and the threads behind it.
pub fn stdio() -> (Connection, Threads) {
    let (server, client) = Connection::memory();
    let Connection {
        sender: to_server,
        receiver: from_server,
    } = client;
    let writer = std::thread::spawn(move || -> io::Result<()> {
        for message in from_server {
            let mut out = io::stdout().lock();
            message.write(&mut out)?;
            out.flush()?;
        }
        Ok(())
    });
    let reader = std::thread::spawn(move || -> io::Result<()> {
        let mut input = io::stdin().lock();
        loop {
            match read(&mut input)? {
                Incoming::End => return Ok(()),
                Incoming::Message(m) => {
                    let exit = matches!(&m, Message::Notification(n) if n.method == "exit");
                    if to_server.send(m).is_err() || exit {
                        return Ok(());
                    }
                }
                Incoming::Malformed { code, why } => {
                    let mut out = io::stdout().lock();
                    write_frame(&mut out, &error_reply(code, &why))?;
                    out.flush()?;
                }
            }
        }
    });
    (server, Threads { reader, writer })
}

/// The reader and writer: joined once the server has dropped its connection.
pub struct Threads {
    reader: JoinHandle<io::Result<()>>,
    writer: JoinHandle<io::Result<()>>,
}

impl Threads {
    /// Waits for the writer to send what is queued. The reader is not waited for: after
    /// `exit` it has returned, and a client that closed without one has closed its end.
    pub fn join(self) -> Result<(), String> {
        let outcome = self
            .writer
            .join()
            .map_err(|_| "the writer stopped".to_string())?;
        drop(self.reader);
        outcome.map_err(|e| e.to_string())
    }
}

/// What one read from the input gave.
#[derive(Debug)]
pub enum Incoming {
    /// The input ended.
    End,
    Message(Message),
    /// A message that cannot be taken: its JSON-RPC error code and why.
    Malformed {
        code: i32,
        why: String,
    },
}

/// JSON-RPC's codes for a body that is not JSON, and for JSON that is not a message.
pub const PARSE_ERROR: i32 = -32700;
pub const INVALID_REQUEST: i32 = -32600;

/// Reads one message. A header line that is not `Name: value` or a body of the wrong
/// size is malformed, and what follows it up to the next blank line is skipped with it.
pub fn read(input: &mut impl BufRead) -> io::Result<Incoming> {
    let mut length: Option<usize> = None;
    let mut bad_header: Option<String> = None;
    let mut line = Vec::new();
    let mut any = false;
    loop {
        line.clear();
        // A header line is short: a longer one is cut, not held.
        if input.by_ref().take(4096).read_until(b'\n', &mut line)? == 0 {
            return Ok(match (any, bad_header) {
                (_, Some(why)) => Incoming::Malformed {
                    code: PARSE_ERROR,
                    why,
                },
                _ => Incoming::End,
            });
        }
        any = true;
        let text = String::from_utf8_lossy(&line);
        let text = text.trim_end_matches(['\r', '\n']);
        if text.is_empty() {
            break;
        }
        match text.split_once(':') {
            Some((name, value)) if name.trim().eq_ignore_ascii_case("content-length") => {
                match value.trim().parse::<usize>() {
                    Ok(n) => length = Some(n),
                    Err(_) => {
                        bad_header.get_or_insert(format!(
                            "Content-Length `{}` is not a size",
                            value.trim()
                        ));
                    }
                }
            }
            Some(_) => {}
            None => {
                bad_header.get_or_insert(format!("`{text}` is not a header"));
            }
        }
    }
    if let Some(why) = bad_header {
        return Ok(Incoming::Malformed {
            code: PARSE_ERROR,
            why,
        });
    }
    let Some(length) = length else {
        return Ok(Incoming::Malformed {
            code: PARSE_ERROR,
            why: "a message without a Content-Length header".to_string(),
        });
    };
    if length > MAX_BODY {
        // Skipped without being held.
        io::copy(&mut input.by_ref().take(length as u64), &mut io::sink())?;
        return Ok(Incoming::Malformed {
            code: PARSE_ERROR,
            why: format!("a message of {length} bytes: at most {MAX_BODY} are read"),
        });
    }
    let mut body = Vec::with_capacity(length);
    input.by_ref().take(length as u64).read_to_end(&mut body)?;
    if body.len() < length {
        return Ok(Incoming::Malformed {
            code: PARSE_ERROR,
            why: format!(
                "the input ended {} bytes into a message of {length}",
                body.len()
            ),
        });
    }
    let json: serde_json::Value = match serde_json::from_slice(&body) {
        Ok(v) => v,
        Err(e) => {
            return Ok(Incoming::Malformed {
                code: PARSE_ERROR,
                why: format!("the message is not JSON: {e}"),
            })
        }
    };
    Ok(match serde_json::from_value::<Message>(json) {
        Ok(m) => Incoming::Message(m),
        Err(e) => Incoming::Malformed {
            code: INVALID_REQUEST,
            why: format!("the JSON is not a request, response or notification: {e}"),
        },
    })
}

/// JSON-RPC's error response to a message that could not be read: its id is unknown.
fn error_reply(code: i32, why: &str) -> String {
    serde_json::json!({
        "jsonrpc": "2.0",
        "id": null,
        "error": { "code": code, "message": why },
    })
    .to_string()
}

fn write_frame(out: &mut impl Write, body: &str) -> io::Result<()> {
    write!(out, "Content-Length: {}\r\n\r\n{body}", body.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    fn all(text: &str) -> Vec<Incoming> {
        let mut input = io::Cursor::new(text.as_bytes().to_vec());
        let mut out = Vec::new();
        loop {
            match read(&mut input).expect("reads") {
                Incoming::End => return out,
                r => out.push(r),
            }
        }
    }

    fn is_message(r: &Incoming, method: &str) -> bool {
        matches!(r, Incoming::Message(Message::Notification(n)) if n.method == method)
    }

    fn code(r: &Incoming) -> Option<i32> {
        match r {
            Incoming::Malformed { code, .. } => Some(*code),
            _ => None,
        }
    }

    #[test]
    fn a_malformed_message_is_answered_and_the_next_one_read() {
        let good = r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#;
        let text = [
            frame(r#"{"jsonrpc":"2.0","id":2,"method":"#),
            frame(good),
            frame(r#"{"hello":1}"#),
            "Content-Length: many\r\n\r\n".to_string(),
            "no colon here\r\n\r\n".to_string(),
            "Content-Type: x\r\n\r\n".to_string(),
            frame(good),
        ]
        .concat();
        let reads = all(&text);
        assert_eq!(reads.len(), 7, "{reads:?}");
        assert_eq!(code(&reads[0]), Some(PARSE_ERROR));
        assert!(is_message(&reads[1], "initialized"));
        assert_eq!(code(&reads[2]), Some(INVALID_REQUEST));
        assert_eq!(code(&reads[3]), Some(PARSE_ERROR));
        assert_eq!(code(&reads[4]), Some(PARSE_ERROR));
        assert_eq!(code(&reads[5]), Some(PARSE_ERROR));
        assert!(is_message(&reads[6], "initialized"));
    }

    #[test]
    fn a_length_beyond_the_bound_asks_for_no_memory() {
        let text = format!("Content-Length: {}\r\n\r\n{{}}", usize::MAX);
        let reads = all(&text);
        assert!(
            matches!(&reads[..], [Incoming::Malformed { why, .. }] if why.contains("at most")),
            "{reads:?}"
        );
        // A body cut short by the end of the input.
        let reads = all("Content-Length: 10\r\n\r\n{}");
        assert!(
            matches!(&reads[..], [Incoming::Malformed { why, .. }] if why.contains("ended 2 bytes")),
            "{reads:?}"
        );
    }
}
