//! `tcasm lsp`: the language server, over standard input and output.
//!
//! One thread, no async runtime: each message is handled to the end before the next is
//! read, and a burst of edits to one document is applied together before it is analysed
//! again, so a client typing fast never queues analyses. Each open document is analysed as
//! the root of its own compilation ([`crate::ide::Analysis`]), reading the open documents'
//! unsaved texts before the files on disk. A request that would panic answers an error and
//! the server goes on.

pub mod convert;
#[cfg(feature = "pp5")]
pub mod cost;
pub mod text;
pub mod transport;

use crate::expand::{FsLoader, LoadError, Loaded, Loader};
use crate::ide::Analysis;
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::{notification as notif, request as req, Url};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use text::Encoding;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A folder to search for included files (after the including file's own folder).
    #[arg(short = 'I', long = "include", value_name = "DIR")]
    pub include: Vec<PathBuf>,
    /// Accepted for editors that pass it; the server always speaks over standard input
    /// and output.
    #[arg(long, hide = true)]
    pub stdio: bool,
}

/// Runs the server on standard input and output until the client shuts it down.
pub fn run(args: &Args) -> super::Result<()> {
    let (connection, threads) = transport::stdio();
    let result = serve(&connection, args.include.clone());
    drop(connection);
    let joined = threads.join();
    result.and(joined.map_err(|e| super::Error::Argument(format!("language server: {e}"))))
}

/// The server's work on one connection: initialize, then every message until `exit`.
pub fn serve(connection: &Connection, include: Vec<PathBuf>) -> super::Result<()> {
    let fail = |e: lsp_server::ProtocolError| {
        if e.channel_is_disconnected() {
            super::Error::Argument("language server: the client closed the connection before `exit`".into())
        } else {
            super::Error::Argument(format!("language server: {e}"))
        }
    };
    let (id, params) = connection.initialize_start().map_err(fail)?;
    let params: lsp_types::InitializeParams = serde_json::from_value(params).unwrap_or_default();
    let encoding = convert::encoding(&params);
    let mut server = Server::new(connection, include, encoding, &params);
    let result = serde_json::json!({
        "capabilities": convert::capabilities(encoding),
        "serverInfo": { "name": "tcasm", "version": env!("CARGO_PKG_VERSION") },
    });
    connection.initialize_finish(id, result).map_err(fail)?;
    server.main_loop().map_err(fail)
}

/// One open document.
#[derive(Debug)]
struct Doc {
    text: String,
    version: i32,
}

struct Server<'c> {
    connection: &'c Connection,
    include: Vec<PathBuf>,
    encoding: Encoding,
    docs: HashMap<Url, Doc>,
    analyses: HashMap<Url, Analysis>,
    /// Each document's Pixel-Planes cycles by source span, computed at the first inlay-hint
    /// request after a change.
    #[cfg(feature = "pp5")]
    cycles: HashMap<Url, Vec<(tcir::debug::SourceSpan, u64)>>,
    /// The documents with diagnostics published, to clear them when fixed or closed.
    published: std::collections::HashSet<Url>,
}

impl std::fmt::Debug for Server<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server").field("docs", &self.docs.len()).finish()
    }
}

/// The path a document's URL names (where it is a file), else the URL itself.
pub fn doc_name(url: &Url) -> String {
    match url.to_file_path() {
        Ok(p) => p.to_string_lossy().into_owned(),
        Err(()) => url.to_string(),
    }
}

/// The URL of a file the front end names `name`.
pub fn name_url(name: &str) -> Option<Url> {
    if let Ok(u) = Url::parse(name) {
        if u.scheme().len() > 1 {
            return Some(u);
        }
    }
    let path = Path::new(name);
    let abs = if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().ok()?.join(path) };
    Url::from_file_path(abs).ok()
}

/// Reads open documents' texts first, then the file system.
struct Overlay<'s> {
    docs: HashMap<String, &'s str>,
    fs: FsLoader,
}

impl Loader for Overlay<'_> {
    fn load(&mut self, from: Option<&str>, name: &str) -> Result<Loaded, LoadError> {
        if from.is_none() {
            if let Some(text) = self.docs.get(name) {
                return Ok(Loaded { key: name.to_string(), shown: name.to_string(), text: text.to_string() });
            }
        }
        for path in self.fs.candidates(from, name) {
            let abs = normalize(&path);
            let key = abs.to_string_lossy().into_owned();
            if let Some(text) = self.docs.get(&key) {
                return Ok(Loaded { key: key.clone(), shown: key, text: text.to_string() });
            }
        }
        let mut found = self.fs.load(from, name)?;
        found.shown = normalize(Path::new(&found.shown)).to_string_lossy().into_owned();
        Ok(found)
    }
}

/// An absolute path without `.` and `..`, found without the file system (the file may
/// exist only in the editor).
fn normalize(path: &Path) -> PathBuf {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(path)).unwrap_or_else(|_| path.to_path_buf())
    };
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

impl<'c> Server<'c> {
    fn new(
        connection: &'c Connection,
        mut include: Vec<PathBuf>,
        encoding: Encoding,
        params: &lsp_types::InitializeParams,
    ) -> Server<'c> {
        // `initializationOptions: { "include": ["dir", ...] }` adds search folders.
        if let Some(dirs) = params.initialization_options.as_ref().and_then(|o| o.get("include")) {
            for d in dirs.as_array().into_iter().flatten().filter_map(|d| d.as_str()) {
                include.push(PathBuf::from(d));
            }
        }
        Server {
            connection,
            include,
            encoding,
            docs: HashMap::new(),
            analyses: HashMap::new(),
            #[cfg(feature = "pp5")]
            cycles: HashMap::new(),
            published: Default::default(),
        }
    }

    fn main_loop(&mut self) -> Result<(), lsp_server::ProtocolError> {
        let mut dirty: Vec<Url> = Vec::new();
        loop {
            // Wait for a message only when nothing is left to analyse.
            let msg = if dirty.is_empty() {
                match self.connection.receiver.recv() {
                    Ok(m) => m,
                    Err(_) => return Ok(()),
                }
            } else {
                match self.connection.receiver.try_recv() {
                    Ok(m) => m,
                    Err(_) => {
                        for url in std::mem::take(&mut dirty) {
                            self.analyse(&url);
                        }
                        continue;
                    }
                }
            };
            match msg {
                Message::Request(r) => {
                    if self.connection.handle_shutdown(&r)? {
                        return Ok(());
                    }
                    // A request reads the analyses as they are after every edit before it.
                    for url in std::mem::take(&mut dirty) {
                        self.analyse(&url);
                    }
                    let id = r.id.clone();
                    let response = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.request(r)))
                        .unwrap_or_else(|_| {
                            Response::new_err(
                                id,
                                ErrorCode::InternalError as i32,
                                "the request failed: an internal error".into(),
                            )
                        });
                    self.send(Message::Response(response));
                }
                Message::Notification(n) => {
                    if n.method == notif::Exit::METHOD {
                        return Ok(());
                    }
                    for url in self.notification(n) {
                        if !dirty.contains(&url) {
                            dirty.push(url);
                        }
                    }
                }
                Message::Response(_) => {}
            }
        }
    }

    fn send(&self, m: Message) {
        // The client has gone where this fails; the loop ends when its channel closes.
        let _ = self.connection.sender.send(m);
    }

    /// Applies a notification; returns the documents to analyse again.
    fn notification(&mut self, n: Notification) -> Vec<Url> {
        match n.method.as_str() {
            notif::DidOpenTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<lsp_types::DidOpenTextDocumentParams>(n.params) else {
                    return Vec::new();
                };
                let url = p.text_document.uri;
                self.docs.insert(
                    url.clone(),
                    Doc { text: p.text_document.text, version: p.text_document.version },
                );
                self.affected(&url)
            }
            notif::DidChangeTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<lsp_types::DidChangeTextDocumentParams>(n.params) else {
                    return Vec::new();
                };
                let url = p.text_document.uri;
                let Some(doc) = self.docs.get_mut(&url) else { return Vec::new() };
                for c in p.content_changes {
                    text::apply(&mut doc.text, c.range, &c.text, self.encoding);
                }
                doc.version = p.text_document.version;
                self.affected(&url)
            }
            notif::DidSaveTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<lsp_types::DidSaveTextDocumentParams>(n.params) else {
                    return Vec::new();
                };
                let url = p.text_document.uri;
                if let (Some(text), Some(doc)) = (p.text, self.docs.get_mut(&url)) {
                    doc.text = text;
                }
                self.affected(&url)
            }
            notif::DidCloseTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<lsp_types::DidCloseTextDocumentParams>(n.params) else {
                    return Vec::new();
                };
                let url = p.text_document.uri;
                self.docs.remove(&url);
                self.analyses.remove(&url);
                #[cfg(feature = "pp5")]
                self.cycles.remove(&url);
                if self.published.remove(&url) {
                    self.publish(&url, Vec::new(), None);
                }
                self.affected(&url)
            }
            _ => Vec::new(),
        }
    }

    /// The open documents whose analysis read `url` (itself included, where open).
    fn affected(&self, url: &Url) -> Vec<Url> {
        let name = doc_name(url);
        let mut out: Vec<Url> = self.docs.contains_key(url).then(|| url.clone()).into_iter().collect();
        for (other, a) in &self.analyses {
            if other != url && self.docs.contains_key(other) && a.file_named(&name).is_some() {
                out.push(other.clone());
            }
        }
        out
    }

    fn analyse(&mut self, url: &Url) {
        let Some(doc) = self.docs.get(url) else { return };
        let version = doc.version;
        let mut loader = Overlay {
            docs: self.docs.iter().map(|(u, d)| (doc_name(u), d.text.as_str())).collect(),
            fs: FsLoader { search: self.include.clone(), ..FsLoader::default() },
        };
        let analysis = Analysis::new(&mut loader, &doc_name(url));
        let diagnostics = convert::diagnostics(&analysis, self.encoding);
        self.analyses.insert(url.clone(), analysis);
        #[cfg(feature = "pp5")]
        self.cycles.remove(url);
        self.published.insert(url.clone());
        self.publish(url, diagnostics, Some(version));
    }

    fn publish(&self, url: &Url, diagnostics: Vec<lsp_types::Diagnostic>, version: Option<i32>) {
        let params = lsp_types::PublishDiagnosticsParams { uri: url.clone(), diagnostics, version };
        self.send(Message::Notification(Notification::new(notif::PublishDiagnostics::METHOD.into(), params)));
    }

    fn request(&mut self, r: Request) -> Response {
        let id = r.id.clone();
        let result = match r.method.as_str() {
            req::HoverRequest::METHOD => self.answer::<req::HoverRequest>(r, |s, p| {
                let at = &p.text_document_position_params;
                s.with(&at.text_document.uri, |a, enc| convert::hover(a, enc, at.position))
            }),
            req::Completion::METHOD => self.answer::<req::Completion>(r, |s, p| {
                let at = &p.text_document_position;
                let files = s.nearby_files(&at.text_document.uri);
                s.with(&at.text_document.uri, |a, enc| convert::completion(a, enc, at.position, &files))
            }),
            req::GotoDefinition::METHOD => self.answer::<req::GotoDefinition>(r, |s, p| {
                let at = &p.text_document_position_params;
                s.with(&at.text_document.uri, |a, enc| {
                    convert::definition(a, enc, &at.text_document.uri, at.position)
                })
            }),
            req::References::METHOD => self.answer::<req::References>(r, |s, p| {
                let at = &p.text_document_position;
                let decl = p.context.include_declaration;
                s.with(&at.text_document.uri, |a, enc| {
                    convert::references(a, enc, &at.text_document.uri, at.position, decl)
                })
            }),
            req::DocumentSymbolRequest::METHOD => self.answer::<req::DocumentSymbolRequest>(r, |s, p| {
                s.with(&p.text_document.uri, convert::symbols)
            }),
            req::SemanticTokensFullRequest::METHOD => self
                .answer::<req::SemanticTokensFullRequest>(r, |s, p| {
                    s.with(&p.text_document.uri, convert::semantic_tokens)
                }),
            req::Formatting::METHOD => self.answer::<req::Formatting>(r, |s, p| {
                s.docs.get(&p.text_document.uri).map(|doc| convert::formatting(&doc.text, s.encoding))
            }),
            req::CodeActionRequest::METHOD => self.answer::<req::CodeActionRequest>(r, |s, p| {
                s.with(&p.text_document.uri, |a, enc| convert::code_actions(a, enc, &p))
            }),
            req::InlayHintRequest::METHOD => self.answer::<req::InlayHintRequest>(r, |s, p| {
                let url = p.text_document.uri.clone();
                let cycles = s.cycles_of(&url);
                s.with(&url, |a, enc| Some(convert::inlay_hints(a, enc, p.range, &cycles)))
            }),
            req::DocumentHighlightRequest::METHOD => {
                self.answer::<req::DocumentHighlightRequest>(r, |s, p| {
                    let at = &p.text_document_position_params;
                    s.with(&at.text_document.uri, |a, enc| convert::document_highlights(a, enc, at.position))
                })
            }
            req::PrepareRenameRequest::METHOD => {
                self.answer_or_refuse::<req::PrepareRenameRequest>(r, |s, p| {
                    match s.analyses.get(&p.text_document.uri) {
                        Some(a) => convert::prepare_rename(a, s.encoding, p.position),
                        None => Ok(None),
                    }
                })
            }
            req::Rename::METHOD => self.answer_or_refuse::<req::Rename>(r, |s, p| {
                let at = &p.text_document_position;
                match s.analyses.get(&at.text_document.uri) {
                    Some(a) => {
                        convert::rename(a, s.encoding, &at.text_document.uri, at.position, &p.new_name)
                    }
                    None => Ok(None),
                }
            }),
            _ => Err((ErrorCode::MethodNotFound, format!("unknown request `{}`", r.method))),
        };
        match result {
            Ok(value) => Response::new_ok(id, value),
            Err((code, message)) => Response::new_err(id, code as i32, message),
        }
    }

    /// Decodes a request's parameters and answers it with `f`.
    fn answer<R: req::Request>(
        &mut self,
        r: Request,
        f: impl FnOnce(&mut Self, R::Params) -> R::Result,
    ) -> Result<serde_json::Value, (ErrorCode, String)>
    where
        R::Result: serde::Serialize,
    {
        let params: R::Params = serde_json::from_value(r.params)
            .map_err(|e| (ErrorCode::InvalidParams, format!("bad parameters for `{}`: {e}", R::METHOD)))?;
        let result = f(self, params);
        serde_json::to_value(result).map_err(|e| (ErrorCode::InternalError, e.to_string()))
    }

    /// [`Server::answer`] for a request the server may refuse with a message the editor
    /// shows (a rename to a name that is taken).
    fn answer_or_refuse<R: req::Request>(
        &mut self,
        r: Request,
        f: impl FnOnce(&mut Self, R::Params) -> Result<R::Result, String>,
    ) -> Result<serde_json::Value, (ErrorCode, String)>
    where
        R::Result: serde::Serialize,
    {
        let params: R::Params = serde_json::from_value(r.params)
            .map_err(|e| (ErrorCode::InvalidParams, format!("bad parameters for `{}`: {e}", R::METHOD)))?;
        let result = f(self, params).map_err(|message| (ErrorCode::RequestFailed, message))?;
        serde_json::to_value(result).map_err(|e| (ErrorCode::InternalError, e.to_string()))
    }

    /// Runs `f` on a document's analysis (`None` where the document is not open).
    fn with<T>(&self, url: &Url, f: impl FnOnce(&Analysis, Encoding) -> Option<T>) -> Option<T> {
        f(self.analyses.get(url)?, self.encoding)
    }

    /// The `.tc` files an `include` in `url` may name: its folder's and the search folders'.
    fn nearby_files(&self, url: &Url) -> Vec<String> {
        let own = url.to_file_path().ok();
        let dirs = own
            .as_ref()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .into_iter()
            .chain(self.include.clone());
        let mut out: Vec<String> = Vec::new();
        for d in dirs {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "tc") && Some(&p) != own.as_ref() {
                    if let Some(n) = p.file_name().map(|n| n.to_string_lossy().into_owned()) {
                        if !out.contains(&n) {
                            out.push(n);
                        }
                    }
                }
            }
        }
        out.sort();
        out
    }

    /// A document's Pixel-Planes cycles per source span (none without the IGC backend).
    #[cfg(feature = "pp5")]
    fn cycles_of(&mut self, url: &Url) -> Vec<(tcir::debug::SourceSpan, u64)> {
        if let Some(c) = self.cycles.get(url) {
            return c.clone();
        }
        let c = self.analyses.get(url).map(cost::cycles).unwrap_or_default();
        self.cycles.insert(url.clone(), c.clone());
        c
    }

    #[cfg(not(feature = "pp5"))]
    fn cycles_of(&mut self, _url: &Url) -> Vec<(tcir::debug::SourceSpan, u64)> {
        Vec::new()
    }
}
