//! `bgl lsp`: a language server over standard input and output (lsp-server), a thin
//! client of [`crate::Session`], one session an open file. It publishes every
//! diagnostic, warnings included, as the text changes; hover shows an element's
//! declaration, its bonds' causality and its state equation; go to definition reaches
//! declarations in the file and components in the libraries (the built-in standard
//! library is written out to a folder under the system's temporary one for the editor to
//! open); completion offers keywords, element kinds, the file's names, components, and
//! an element's variables after `name.`; document symbols list models, components and
//! their declarations.

mod document;
mod position;
mod transport;

use document::Document;
use lsp_server::{Connection, Message, Notification, Request, Response};
use lsp_types as lsp;
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Serves one client on standard input and output until it says `exit`; the component
/// libraries are those in `libraries` (and the standard library).
pub fn serve(libraries: &[PathBuf]) -> Result<(), String> {
    let (connection, io) = transport::stdio();
    let capabilities = lsp::ServerCapabilities {
        text_document_sync: Some(lsp::TextDocumentSyncCapability::Kind(
            lsp::TextDocumentSyncKind::FULL,
        )),
        hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
        definition_provider: Some(lsp::OneOf::Left(true)),
        completion_provider: Some(lsp::CompletionOptions {
            trigger_characters: Some(vec![".".to_string()]),
            ..lsp::CompletionOptions::default()
        }),
        document_symbol_provider: Some(lsp::OneOf::Left(true)),
        ..lsp::ServerCapabilities::default()
    };
    let capabilities = serde_json::to_value(capabilities).map_err(|e| e.to_string())?;
    connection
        .initialize(capabilities)
        .map_err(|e| e.to_string())?;
    let mut server = Server {
        connection: &connection,
        libraries,
        documents: HashMap::new(),
    };
    for message in &connection.receiver {
        match message {
            Message::Request(request) => {
                if connection
                    .handle_shutdown(&request)
                    .map_err(|e| e.to_string())?
                {
                    break;
                }
                server.answer(request);
            }
            Message::Notification(n) => server.notice(n),
            Message::Response(_) => {}
        }
    }
    drop(server);
    drop(connection);
    io.join()
}

struct Server<'a> {
    connection: &'a Connection,
    libraries: &'a [PathBuf],
    documents: HashMap<String, Document>,
}

impl Server<'_> {
    fn send(&self, message: Message) {
        // A client that has gone away is told nothing more; the loop ends with its input.
        let _ = self.connection.sender.send(message);
    }

    fn notice(&mut self, n: Notification) {
        let uri = match n.method.as_str() {
            lsp::notification::DidOpenTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<lsp::DidOpenTextDocumentParams>(n.params)
                else {
                    return;
                };
                let name = uri_path(&p.text_document.uri).map_or_else(
                    || p.text_document.uri.as_str().to_string(),
                    |p| p.display().to_string(),
                );
                let doc = Document::new(name, &p.text_document.text, self.libraries);
                self.documents
                    .insert(p.text_document.uri.as_str().to_string(), doc);
                p.text_document.uri
            }
            lsp::notification::DidChangeTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<lsp::DidChangeTextDocumentParams>(n.params)
                else {
                    return;
                };
                let (Some(doc), Some(change)) = (
                    self.documents.get_mut(p.text_document.uri.as_str()),
                    p.content_changes.into_iter().last(),
                ) else {
                    return;
                };
                doc.update(&change.text);
                p.text_document.uri
            }
            lsp::notification::DidCloseTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp::DidCloseTextDocumentParams>(n.params) {
                    self.documents.remove(p.text_document.uri.as_str());
                    self.publish(&p.text_document.uri, Vec::new());
                }
                return;
            }
            _ => return,
        };
        let diagnostics = self.documents[uri.as_str()].diagnostics(&uri);
        self.publish(&uri, diagnostics);
    }

    fn publish(&self, uri: &lsp::Uri, diagnostics: Vec<lsp::Diagnostic>) {
        let params = lsp::PublishDiagnosticsParams::new(uri.clone(), diagnostics, None);
        self.send(Message::Notification(Notification::new(
            lsp::notification::PublishDiagnostics::METHOD.to_string(),
            params,
        )));
    }

    fn answer(&self, request: Request) {
        let id = request.id.clone();
        let result = self.result(request);
        let response = match result {
            Ok(value) => Response::new_ok(id, value),
            Err(message) => {
                Response::new_err(id, lsp_server::ErrorCode::InvalidParams as i32, message)
            }
        };
        self.send(Message::Response(response));
    }

    /// The answer to a request, as JSON (null where there is nothing to say).
    fn result(&self, request: Request) -> Result<serde_json::Value, String> {
        let json = |v: serde_json::Value| Ok(v);
        let at = |p: &lsp::TextDocumentPositionParams| {
            let doc = self.documents.get(p.text_document.uri.as_str())?;
            Some((doc, doc.lines().offset(p.position)))
        };
        match request.method.as_str() {
            lsp::request::HoverRequest::METHOD => {
                let p: lsp::HoverParams = parse(request.params)?;
                let hover = at(&p.text_document_position_params).and_then(|(doc, offset)| {
                    Some(lsp::Hover {
                        contents: lsp::HoverContents::Markup(lsp::MarkupContent {
                            kind: lsp::MarkupKind::Markdown,
                            value: doc.hover(offset)?,
                        }),
                        range: None,
                    })
                });
                json(serde_json::to_value(hover).unwrap_or_default())
            }
            lsp::request::GotoDefinition::METHOD => {
                let p: lsp::GotoDefinitionParams = parse(request.params)?;
                let uri = p.text_document_position_params.text_document.uri.clone();
                let places =
                    at(&p.text_document_position_params).map_or_else(Vec::new, |(doc, offset)| {
                        doc.definition(offset)
                            .into_iter()
                            .filter_map(|place| location(doc, &uri, place))
                            .collect()
                    });
                json(
                    serde_json::to_value(lsp::GotoDefinitionResponse::Array(places))
                        .unwrap_or_default(),
                )
            }
            lsp::request::Completion::METHOD => {
                let p: lsp::CompletionParams = parse(request.params)?;
                let items = at(&p.text_document_position)
                    .map_or_else(Vec::new, |(doc, offset)| doc.completion(offset));
                json(
                    serde_json::to_value(lsp::CompletionResponse::Array(items)).unwrap_or_default(),
                )
            }
            lsp::request::DocumentSymbolRequest::METHOD => {
                let p: lsp::DocumentSymbolParams = parse(request.params)?;
                let symbols = self
                    .documents
                    .get(p.text_document.uri.as_str())
                    .map_or_else(Vec::new, Document::symbols);
                json(
                    serde_json::to_value(lsp::DocumentSymbolResponse::Nested(symbols))
                        .unwrap_or_default(),
                )
            }
            other => Err(format!("bgl lsp does not answer {other}")),
        }
    }
}

fn parse<T: serde::de::DeserializeOwned>(params: serde_json::Value) -> Result<T, String> {
    serde_json::from_value(params).map_err(|e| e.to_string())
}

/// A place as the editor opens it: in the document itself, in a library file, or in the
/// standard library written out under the temporary folder.
fn location(doc: &Document, uri: &lsp::Uri, place: document::Place) -> Option<lsp::Location> {
    let (name, text) = doc.source(place.file);
    let lines = position::Lines::new(text);
    let range = lines.range(place.span.start as usize, place.span.end as usize);
    if place.file == doc.file() {
        return Some(lsp::Location::new(uri.clone(), range));
    }
    let path = if Path::new(name).is_file() {
        std::fs::canonicalize(name).ok()?
    } else {
        // The standard library is built in: a copy for the editor, made once.
        let copy = std::env::temp_dir()
            .join(format!("bgl-{}", env!("CARGO_PKG_VERSION")))
            .join(name);
        if std::fs::read_to_string(&copy).ok().as_deref() != Some(text) {
            std::fs::create_dir_all(copy.parent()?).ok()?;
            std::fs::write(&copy, text).ok()?;
        }
        copy
    };
    Some(lsp::Location::new(file_uri(&path)?, range))
}

/// `file:///…` with the path's bytes percent-encoded where a URI needs it.
fn file_uri(path: &Path) -> Option<lsp::Uri> {
    let mut text = String::from("file://");
    for b in path.to_str()?.bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            text.push(b as char);
        } else {
            text.push_str(&format!("%{b:02X}"));
        }
    }
    lsp::Uri::from_str(&text).ok()
}

/// The path of a `file:` URI, percent-decoded.
fn uri_path(uri: &lsp::Uri) -> Option<PathBuf> {
    let rest = uri.as_str().strip_prefix("file://")?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |k: usize| bytes.get(k).and_then(|c| (*c as char).to_digit(16));
        match (bytes[i], hex(i + 1), hex(i + 2)) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}
