//! `bgl lsp` driven over its standard input and output with the protocol's messages, as
//! an editor drives it.

use crate::common;
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

struct Client {
    child: Child,
    input: ChildStdin,
    output: BufReader<ChildStdout>,
    next: i64,
}

impl Client {
    fn start() -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_bgl"))
            .arg("lsp")
            .current_dir(common::root())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("bgl lsp starts");
        let input = child.stdin.take().expect("its input");
        let output = BufReader::new(child.stdout.take().expect("its output"));
        let mut c = Client {
            child,
            input,
            output,
            next: 1,
        };
        let init = c.request("initialize", json!({"capabilities": {}}));
        assert!(
            init["result"]["capabilities"]["hoverProvider"] == json!(true),
            "{init}"
        );
        c.notify("initialized", json!({}));
        c
    }

    fn write(&mut self, message: Value) {
        let body = message.to_string();
        write!(self.input, "Content-Length: {}\r\n\r\n{body}", body.len()).expect("written");
        self.input.flush().expect("flushed");
    }

    fn read(&mut self) -> Value {
        let mut length = 0;
        loop {
            let mut line = String::new();
            self.output.read_line(&mut line).expect("a header");
            if line.trim().is_empty() {
                break;
            }
            if let Some(n) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                length = n.trim().parse().expect("a length");
            }
        }
        let mut body = vec![0; length];
        self.output.read_exact(&mut body).expect("the body");
        serde_json::from_slice(&body).expect("JSON")
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.write(json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    /// Sends a request and reads up to its answer (notifications in between are dropped).
    fn request(&mut self, method: &str, params: Value) -> Value {
        let id = self.next;
        self.next += 1;
        self.write(json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        loop {
            let m = self.read();
            if m["id"] == json!(id) {
                return m;
            }
        }
    }

    fn diagnostics(&mut self) -> Value {
        loop {
            let m = self.read();
            if m["method"] == "textDocument/publishDiagnostics" {
                return m["params"].clone();
            }
        }
    }

    fn finish(mut self) {
        let r = self.request("shutdown", Value::Null);
        assert!(r.get("error").is_none(), "{r}");
        self.notify("exit", Value::Null);
        assert!(self.child.wait().expect("it ends").success());
    }
}

fn at(uri: &str, line: usize, character: usize) -> Value {
    json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": character}})
}

/// The line and column of the first `needle` in `text` (plus `shift` characters).
fn find(text: &str, needle: &str, shift: usize) -> (usize, usize) {
    let offset = text.find(needle).expect("in the text") + shift;
    let line = text[..offset].matches('\n').count();
    let column = offset - text[..offset].rfind('\n').map_or(0, |i| i + 1);
    (line, column)
}

/// Diagnostics while typing (an error with its code and place, then none once mended),
/// hover with the law, causality and state equation, definition, completion and symbols.
#[test]
fn the_language_server_answers_as_an_editor_asks() {
    let mut c = Client::start();
    let uri = "file:///tmp/bgl-lsp-test/mass_spring_damper.bgl";
    let text = common::read("examples/mass_spring_damper.bgl");
    let broken = text.replace("bond v -> damper;", "bond v -> dampr;");
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "bgl", "version": 1, "text": broken}}),
    );
    let d = c.diagnostics();
    assert_eq!(d["uri"], uri);
    let first = &d["diagnostics"][0];
    assert_eq!(first["code"], "E0301", "{d}");
    assert_eq!(first["severity"], 1);
    assert!(first["message"]
        .as_str()
        .unwrap_or("")
        .contains("did you mean `damper`?"));
    let (line, column) = find(&broken, "dampr", 0);
    assert_eq!(
        first["range"]["start"],
        json!({"line": line, "character": column})
    );
    assert_eq!(
        first["range"]["end"],
        json!({"line": line, "character": column + 5})
    );

    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": text}]}),
    );
    assert_eq!(c.diagnostics()["diagnostics"], json!([]));

    // A warning is published too: a parameter nothing reads.
    let unused = text.replace(
        "parameter Real F",
        "parameter Real unused = 1;\n  parameter Real F",
    );
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 3}, "contentChanges": [{"text": unused}]}),
    );
    let d = c.diagnostics();
    assert_eq!(d["diagnostics"][0]["code"], "W0216", "{d}");
    assert_eq!(d["diagnostics"][0]["severity"], 2);
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 4}, "contentChanges": [{"text": text}]}),
    );
    c.diagnostics();

    let (line, column) = find(&text, "bond v -> mass", 11);
    let hover = c.request("textDocument/hover", at(uri, line, column));
    let shown = hover["result"]["contents"]["value"]
        .as_str()
        .unwrap_or("")
        .to_string();
    for part in [
        "**I** `mass`",
        "I  mass(I = m);",
        "storage mass: integral causality",
        "der(mass.p) = F - k*spring.q - b*mass.p/m",
    ] {
        assert!(shown.contains(part), "{part:?} in {shown}");
    }

    let definition = c.request("textDocument/definition", at(uri, line, column));
    let (dline, dcolumn) = find(&text, "mass(I = m)", 0);
    assert_eq!(
        definition["result"],
        json!([{"uri": uri, "range": {"start": {"line": dline, "character": dcolumn}, "end": {"line": dline, "character": dcolumn + 4}}}])
    );

    let labels = |r: &Value| -> Vec<String> {
        r["result"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|i| i["label"].as_str().unwrap_or("").to_string())
            .collect()
    };
    let everything = labels(&c.request("textDocument/completion", at(uri, line, 0)));
    for label in ["Se", "TF", "parameter", "k", "damper", "Mechanical.Mass"] {
        assert!(
            everything.iter().any(|l| l == label),
            "{label} in {everything:?}"
        );
    }
    let typed = text.replace(
        "bond v -> mass;",
        "bond v -> mass;\n  output Real x = mass.",
    );
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 5}, "contentChanges": [{"text": typed}]}),
    );
    c.diagnostics();
    let (tline, tcolumn) = find(&typed, "= mass.", 7);
    assert_eq!(
        labels(&c.request("textDocument/completion", at(uri, tline, tcolumn))),
        ["e", "f", "p"]
    );

    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 6}, "contentChanges": [{"text": text}]}),
    );
    c.diagnostics();
    let symbols = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": uri}}),
    );
    let model = &symbols["result"][0];
    assert_eq!(model["name"], "MassSpringDamper");
    let children: Vec<&str> = model["children"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|s| s["name"].as_str())
        .collect();
    assert_eq!(
        children,
        ["m", "k", "b", "F", "force", "mass", "spring", "damper", "v"]
    );

    // A request it does not answer is an error response, not the end of the server.
    let unknown = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": uri}, "options": {"tabSize": 2, "insertSpaces": true}}),
    );
    assert!(unknown.get("error").is_some(), "{unknown}");
    c.finish();
}

/// Go to definition from a component's type reaches its declaration in the standard
/// library: a file the editor can open, with the component's name at the range given.
#[test]
fn definition_reaches_into_the_standard_library() {
    let mut c = Client::start();
    let uri = "file:///tmp/bgl-lsp-test/landing_gear_components.bgl";
    let text = common::read("examples/landing_gear_components.bgl").replace(
        "  experiment(",
        "  output Real speed = body.mass.f;\n  experiment(",
    );
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "bgl", "version": 1, "text": text}}),
    );
    assert_eq!(c.diagnostics()["diagnostics"], json!([]));
    let (line, column) = find(&text, "Spring tyre", 2);
    let definition = c.request("textDocument/definition", at(uri, line, column));
    let place = &definition["result"][0];
    let file = place["uri"]
        .as_str()
        .expect("a URI")
        .strip_prefix("file://")
        .expect("a file");
    assert!(file.ends_with("stdlib/mechanical.bgl"), "{file}");
    let library = std::fs::read_to_string(file).expect("the library, written out");
    let start = &place["range"]["start"];
    let line = library
        .lines()
        .nth(start["line"].as_u64().expect("a line") as usize)
        .expect("the line");
    let from = start["character"].as_u64().expect("a column") as usize;
    assert!(line[from..].starts_with("Spring"), "{line}");
    // Hover on an instance of a component sums it up.
    let (line, column) = find(&text, "Spring tyre", 8);
    let hover = c.request("textDocument/hover", at(uri, line, column));
    let shown = hover["result"]["contents"]["value"].as_str().unwrap_or("");
    assert!(
        shown.contains("a component instance") && shown.contains("tyre."),
        "{shown}"
    );
    // A component's port, written in a bond, is its instance's.
    let (line, column) = find(&text, "bond tyre.b", 6);
    let hover = c.request("textDocument/hover", at(uri, line, column));
    let shown = hover["result"]["contents"]["value"].as_str().unwrap_or("");
    assert!(shown.contains("`tyre.spring`"), "{shown}");
    // A component's element, declared in the library: its declaration quoted from there.
    let (line, column) = find(&text, "body.mass.f", 3);
    let hover = c.request("textDocument/hover", at(uri, line, column));
    let shown = hover["result"]["contents"]["value"].as_str().unwrap_or("");
    assert!(
        shown.contains("**I** `body.mass`") && shown.contains("I mass("),
        "{shown}"
    );
    // With its bond's units, from the Mass's translation port.
    assert!(shown.contains("units: effort in N, flow in m/s"), "{shown}");
    c.finish();
}

/// A message that cannot be read (not JSON, JSON that is not a message, a length that
/// is not a number or too large to hold) is answered with JSON-RPC's error and id null,
/// and the server goes on answering the messages after it.
#[test]
fn a_malformed_message_is_answered_and_the_server_goes_on() {
    let mut c = Client::start();
    let raw = |c: &mut Client, bytes: &str| {
        c.input.write_all(bytes.as_bytes()).expect("written");
        c.input.flush().expect("flushed");
        c.read()
    };
    let cut = r#"{"jsonrpc":"2.0","id":7,"method":"#;
    let reply = raw(
        &mut c,
        &format!("Content-Length: {}\r\n\r\n{cut}", cut.len()),
    );
    assert_eq!(reply["id"], Value::Null, "{reply}");
    assert_eq!(reply["error"]["code"], json!(-32700), "{reply}");
    let reply = raw(&mut c, "Content-Length: 11\r\n\r\n{\"hello\":1}");
    assert_eq!(reply["error"]["code"], json!(-32600), "{reply}");
    let reply = raw(&mut c, "Content-Length: lots\r\n\r\n");
    assert_eq!(reply["error"]["code"], json!(-32700), "{reply}");
    // Skipped without being held: 65 MB of spaces, past the 64 MB bound.
    let n = 65 << 20;
    c.input
        .write_all(format!("Content-Length: {n}\r\n\r\n").as_bytes())
        .expect("written");
    let spaces = vec![b' '; 1 << 20];
    for _ in 0..65 {
        c.input.write_all(&spaces).expect("written");
    }
    let reply = c.read();
    assert!(
        reply["error"]["message"]
            .as_str()
            .is_some_and(|m| m.contains("at most")),
        "{reply}"
    );
    let uri = "file:///tmp/bgl-lsp-test/after.bgl";
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "bgl", "version": 1,
            "text": "model M\n  R r(R = 1);\nend M;"}}),
    );
    assert_eq!(c.diagnostics()["diagnostics"][0]["code"], json!("E0303"));
    c.finish();
}
