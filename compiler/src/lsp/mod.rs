//! `descent lsp`: the language server, on stdio.
//!
//! Synchronous, on rust-analyzer's `lsp-server` (messages) and `lsp-types` (the protocol's
//! types): one loop reads a message, answers it and publishes diagnostics. Every open document
//! is checked again on every change with [`compiler::check::check`] and [`compiler::check::analyze`]
//! (what `solve` would reject before solving) through [`Overlay`] (open
//! documents from memory, their imports from disk), and the result is kept for hover,
//! definition, references, completion, code actions and semantic tokens until the next change.
//!
//! Architecture invariant: this folder uses the compiler's library (`check`, the `Index`,
//! `dsl::format`), never the CLI's modules; the checker knows nothing of LSP.
//!
//! Never a crash: a malformed message gets an error response (or a log line on stderr when
//! it has no id), an unknown method `MethodNotFound`, a position past the text a null result,
//! and a handler that panics anyway an `InternalError`.

mod analysis;
mod prelude;
mod protocol;
mod text;
mod tokens;
mod transport;

use std::collections::{BTreeMap, BTreeSet};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use compiler::check::{Analysis, CheckResult};
use compiler::{DiskLoader, FileLoader, LoadError};
use lsp_server::{ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::Uri;

use transport::Incoming;

/// Runs the server on stdin/stdout until `exit`; the exit code is 0 after a `shutdown`
/// request, 1 otherwise (the protocol's rule).
pub fn run() -> u8 {
    let stdin = io::stdin();
    let mut input = stdin.lock();
    let stdout = io::stdout();
    let mut server = Server::new(stdout.lock());
    loop {
        match transport::read(&mut input) {
            Ok(Some(incoming)) => {
                if let Some(code) = server.handle(incoming) {
                    return code;
                }
            }
            Ok(None) => {
                log("the client closed the connection without `exit`");
                return 1;
            }
            Err(e) => {
                log(&format!("cannot read from the client: {e}"));
                return 1;
            }
        }
        if server.broken {
            log("cannot write to the client");
            return 1;
        }
    }
}

/// A log line on stderr (where clients show a server's log).
fn log(line: &str) {
    let _ = writeln!(io::stderr(), "descent lsp: {line}");
}

/// An open document.
struct Document {
    uri: Uri,
    /// The path it is checked under (the `file:` URI's path, normalized; the URI itself for
    /// other schemes, whose imports are then not found).
    path: PathBuf,
    text: String,
    version: i32,
    /// The check of this text.
    result: CheckResult,
    /// What `solve` would decide about each of its missions ([`compiler::check::analyze`]):
    /// the method and what each constraint becomes, for hovers on constraints.
    analyses: Vec<Analysis>,
}

/// Open documents from memory, every other file from disk.
struct Overlay<'d> {
    docs: &'d BTreeMap<String, Document>,
}

impl Overlay<'_> {
    fn open(&self, path: &Path) -> Option<&Document> {
        self.docs.values().find(|d| d.path == path)
    }
}

impl FileLoader for Overlay<'_> {
    fn load(&self, path: &Path) -> Result<String, LoadError> {
        match self.open(path) {
            Some(d) => Ok(d.text.clone()),
            None => DiskLoader.load(path),
        }
    }

    fn canonical(&self, path: &Path) -> Option<PathBuf> {
        match self.open(path) {
            // Still open when deleted from disk: then its path is its identity.
            Some(d) => DiskLoader.canonical(path).or_else(|| Some(d.path.clone())),
            None => DiskLoader.canonical(path),
        }
    }
}

struct Server<W: Write> {
    out: W,
    /// Set when writing to the client failed.
    broken: bool,
    initialized: bool,
    shutdown: bool,
    /// By URI (as the client spelled it).
    docs: BTreeMap<String, Document>,
    /// For each open document, the other files it published diagnostics for (cleared when
    /// they have none any more).
    published: BTreeMap<String, BTreeSet<String>>,
}

impl<W: Write> Server<W> {
    fn new(out: W) -> Server<W> {
        Server {
            out,
            broken: false,
            initialized: false,
            shutdown: false,
            docs: BTreeMap::new(),
            published: BTreeMap::new(),
        }
    }

    fn send(&mut self, message: Message) {
        if message.write(&mut self.out).is_err() {
            self.broken = true;
        }
    }

    fn notify(&mut self, method: &str, params: impl serde::Serialize) {
        self.send(Message::Notification(Notification::new(
            method.to_string(),
            params,
        )));
    }

    /// Handles one message; `Some(exit code)` on `exit`.
    fn handle(&mut self, incoming: Incoming) -> Option<u8> {
        let message = match incoming {
            Incoming::Message(m) => m,
            Incoming::Malformed { reason, id, code } => {
                log(&format!("malformed message: {reason}"));
                let id = id.unwrap_or(serde_json::Value::Null);
                let reply = serde_json::json!({
                    "jsonrpc": "2.0",
                    "id": id,
                    "error": { "code": code as i32, "message": reason },
                });
                if transport::write(&mut self.out, &reply).is_err() {
                    self.broken = true;
                }
                return None;
            }
        };
        match message {
            Message::Request(req) => {
                let id = req.id.clone();
                let method = req.method.clone();
                let reply =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.request(req)))
                        .unwrap_or_else(|_| {
                            log(&format!("internal error answering `{method}`"));
                            Response::new_err(
                                id,
                                ErrorCode::InternalError as i32,
                                format!("internal error answering `{method}`"),
                            )
                        });
                self.send(Message::Response(reply));
                None
            }
            Message::Notification(n) => {
                if n.method == "exit" {
                    return Some(if self.shutdown { 0 } else { 1 });
                }
                let method = n.method.clone();
                let done =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.notification(n)));
                if done.is_err() {
                    log(&format!("internal error handling `{method}`"));
                }
                None
            }
            // We send no requests, so no response is awaited.
            Message::Response(_) => None,
        }
    }

    fn request(&mut self, req: Request) -> Response {
        let Request { id, method, params } = req;
        if method == "initialize" {
            if self.initialized {
                return error(id, ErrorCode::InvalidRequest, "already initialized");
            }
            self.initialized = true;
            return Response::new_ok(id, protocol::initialize_result());
        }
        if !self.initialized {
            return error(id, ErrorCode::ServerNotInitialized, "not initialized yet");
        }
        if self.shutdown {
            return error(id, ErrorCode::InvalidRequest, "the server is shutting down");
        }
        match method.as_str() {
            "shutdown" => {
                self.shutdown = true;
                Response::new_ok(id, serde_json::Value::Null)
            }
            "textDocument/hover" => self.answer(id, params, protocol::hover),
            "textDocument/definition" => self.answer(id, params, protocol::definition),
            "textDocument/references" => self.answer(id, params, protocol::references),
            "textDocument/completion" => self.answer(id, params, protocol::completion),
            "textDocument/documentSymbol" => self.answer(id, params, protocol::document_symbols),
            "textDocument/formatting" => self.answer(id, params, protocol::formatting),
            "textDocument/codeAction" => self.answer(id, params, protocol::code_actions),
            "textDocument/semanticTokens/full" => {
                self.answer(id, params, protocol::semantic_tokens)
            }
            _ => error(
                id,
                ErrorCode::MethodNotFound,
                &format!("unknown method `{method}`"),
            ),
        }
    }

    /// Parses the params of a document request and answers it from the open documents.
    fn answer<P: serde::de::DeserializeOwned, R: serde::Serialize>(
        &self,
        id: RequestId,
        params: serde_json::Value,
        f: fn(&BTreeMap<String, Document>, P) -> Result<R, String>,
    ) -> Response {
        match serde_json::from_value::<P>(params) {
            Ok(p) => match f(&self.docs, p) {
                Ok(r) => Response::new_ok(id, r),
                Err(why) => error(id, ErrorCode::RequestFailed, &why),
            },
            Err(e) => error(id, ErrorCode::InvalidParams, &format!("bad params: {e}")),
        }
    }

    fn notification(&mut self, n: Notification) {
        use lsp_types::{
            DidChangeTextDocumentParams, DidCloseTextDocumentParams, DidOpenTextDocumentParams,
        };
        if !self.initialized {
            return;
        }
        match n.method.as_str() {
            "textDocument/didOpen" => {
                match serde_json::from_value::<DidOpenTextDocumentParams>(n.params) {
                    Ok(p) => {
                        let d = p.text_document;
                        self.set_text(d.uri, d.text, d.version);
                    }
                    Err(e) => log(&format!("bad didOpen params: {e}")),
                }
            }
            "textDocument/didChange" => {
                match serde_json::from_value::<DidChangeTextDocumentParams>(n.params) {
                    Ok(p) => {
                        // Full sync: the last change holds the whole text.
                        let Some(change) = p.content_changes.into_iter().next_back() else {
                            return;
                        };
                        if change.range.is_some() {
                            log("ignored an incremental change (the server asked for full sync)");
                            return;
                        }
                        let d = p.text_document;
                        if !self.docs.contains_key(d.uri.as_str()) {
                            log(&format!(
                                "didChange of `{}`, which is not open",
                                d.uri.as_str()
                            ));
                        }
                        self.set_text(d.uri, change.text, d.version);
                    }
                    Err(e) => log(&format!("bad didChange params: {e}")),
                }
            }
            "textDocument/didClose" => {
                match serde_json::from_value::<DidCloseTextDocumentParams>(n.params) {
                    Ok(p) => {
                        let uri = p.text_document.uri;
                        if self.docs.remove(uri.as_str()).is_some() {
                            let mut clear: Vec<String> = self
                                .published
                                .remove(uri.as_str())
                                .unwrap_or_default()
                                .into_iter()
                                .collect();
                            clear.push(uri.as_str().to_string());
                            for u in clear {
                                self.publish(&u, Vec::new(), None);
                            }
                            self.recheck_all();
                        }
                    }
                    Err(e) => log(&format!("bad didClose params: {e}")),
                }
            }
            // `initialized`, `$/cancelRequest`, `workspace/didChangeConfiguration`, …
            _ => {}
        }
    }

    /// Stores a document's new text, then checks every open document again (one may import
    /// another) and publishes their diagnostics. The previous check stays until the new one
    /// replaces it (freed after publishing, in [`Server::recheck_all`]).
    fn set_text(&mut self, uri: Uri, text: String, version: i32) {
        if let Some(doc) = self.docs.get_mut(uri.as_str()) {
            doc.text = text;
            doc.version = version;
            self.recheck_all();
            return;
        }
        let path = text::uri_to_path(&uri)
            .map(|p| compiler::check::normalize(&p))
            .unwrap_or_else(|| PathBuf::from(uri.as_str()));
        let placeholder = CheckResult {
            sources: Default::default(),
            program: None,
            diagnostics: Vec::new(),
            index: Default::default(),
        };
        self.docs.insert(
            uri.as_str().to_string(),
            Document {
                uri,
                path,
                text,
                version,
                result: placeholder,
                analyses: Vec::new(),
            },
        );
        self.recheck_all();
    }

    fn recheck_all(&mut self) {
        let keys: Vec<String> = self.docs.keys().cloned().collect();
        let mut retired = Vec::with_capacity(keys.len());
        for key in &keys {
            let Some(doc) = self.docs.get(key) else {
                continue;
            };
            let mut result = compiler::check::check(&doc.path, &Overlay { docs: &self.docs });
            // What `solve` would reject before solving (E04xx, E05xx), as `descent check` does.
            let analyses = compiler::check::analyze(&mut result);
            if let Some(doc) = self.docs.get_mut(key) {
                let old = std::mem::replace(&mut doc.result, result);
                doc.analyses = analyses;
                retired.push(old);
            }
        }
        for key in &keys {
            self.publish_for(key);
        }
        // Freeing the previous checks (every tree, item and expression of every file) costs a
        // tenth of a re-check: done after the diagnostics are out, not before
        // (docs/performance.md, "Language server").
        drop(retired);
    }

    /// Publishes the diagnostics of one document's check: its own, and those of the files it
    /// imports that are not open themselves.
    fn publish_for(&mut self, key: &str) {
        let Some(doc) = self.docs.get(key) else {
            return;
        };
        let mut by_file = protocol::diagnostics_by_file(doc);
        let own = by_file.remove(key).unwrap_or_default();
        let version = doc.version;
        let mut others = BTreeSet::new();
        let mut batches = Vec::new();
        for (uri, diags) in by_file {
            if self.docs.contains_key(&uri) {
                continue; // its own check publishes it
            }
            others.insert(uri.clone());
            batches.push((uri, diags));
        }
        let before = self.published.remove(key).unwrap_or_default();
        self.publish(key, own, Some(version));
        for (uri, diags) in batches {
            self.publish(&uri, diags, None);
        }
        for gone in before.difference(&others) {
            if !self.docs.contains_key(gone) {
                self.publish(gone, Vec::new(), None);
            }
        }
        self.published.insert(key.to_string(), others);
    }

    fn publish(
        &mut self,
        uri: &str,
        diagnostics: Vec<lsp_types::Diagnostic>,
        version: Option<i32>,
    ) {
        let Ok(uri) = uri.parse::<Uri>() else { return };
        self.notify(
            "textDocument/publishDiagnostics",
            lsp_types::PublishDiagnosticsParams {
                uri,
                diagnostics,
                version,
            },
        );
    }
}

fn error(id: RequestId, code: ErrorCode, message: &str) -> Response {
    Response::new_err(id, code as i32, message.to_string())
}
