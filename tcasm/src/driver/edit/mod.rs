//! `tcasm edit`: the live texture editor, a page in the user's browser served from here.
//!
//! An HTTP server on 127.0.0.1 (axum on tokio) serves the page, whose files are built into
//! the binary, and one WebSocket per open page. Each WebSocket has a thread of its own
//! running a [`session::Session`]: the page's messages queue to it, and a burst of them (a
//! scrub faster than the frames) is answered by its last edit alone. The file watcher
//! (`notify`) tells every session when the file changes on disk. docs/editor.md says how to
//! use it and how it works.
//!
//! Safe by default: it listens on the loopback address only; every request must carry the
//! random token printed in the URL; the Host header must name the loopback address (no DNS
//! rebinding) and the Origin header, where a browser sends one (always, for a WebSocket),
//! this server; the session reads and writes only the file it was started on and reads
//! only included files inside its folder and the `-I` folders.

mod files;
mod scene_view;
pub mod session;

use super::engines::Kind;
use super::{parse_engine, Error, Result};
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde_json::{json, Value as Json};
use session::{Config, Out, Session};
use std::path::PathBuf;
use std::sync::{mpsc, Arc};
use tokio::sync::broadcast;

/// `tcasm edit`'s arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The T-code file (or scene file) to edit.
    pub file: PathBuf,
    /// A folder to search for included files (after the file's own folder).
    #[arg(short = 'I', long = "include", value_name = "DIR")]
    pub include: Vec<PathBuf>,
    /// The picture's size: `N` for N×N, or `WxH`. Default: 512 for a texture, the
    /// camera's (at most 640 wide) for a scene.
    #[arg(long, value_parser = super::render::parse_size)]
    pub size: Option<(u32, u32)>,
    /// The port to listen on (on 127.0.0.1); 0, the default, picks a free one.
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// Print the URL without opening a browser.
    #[arg(long)]
    pub no_open: bool,
    /// What renders the picture (as for `tcasm render`).
    #[arg(long, value_parser = parse_engine)]
    pub backend: Option<Kind>,
}

/// What every request handler shares.
#[derive(Debug)]
struct Shared {
    config: Config,
    token: String,
    /// The `host:port` names the server answers to.
    hosts: [String; 2],
    /// Told when the file changes on disk.
    disk: broadcast::Sender<()>,
}

/// Runs the editor's server until interrupted.
pub fn run(args: &Args) -> Result<()> {
    if !args.file.is_file() {
        return Err(Error::Argument(format!("tcasm edit: `{}` is not a file", args.file.display())));
    }
    if args.size.is_some_and(|(w, h)| w as u64 * h as u64 > 4096 * 4096) {
        return Err(Error::Argument("tcasm edit: --size: at most 4096×4096 pixels".into()));
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| Error::Argument(format!("tcasm edit: cannot start: {e}")))?;
    runtime.block_on(serve(args))
}

async fn serve(args: &Args) -> Result<()> {
    let fail = |e: std::io::Error| Error::Argument(format!("tcasm edit: {e}"));
    let listener = tokio::net::TcpListener::bind(("127.0.0.1", args.port)).await.map_err(fail)?;
    let port = listener.local_addr().map_err(fail)?.port();
    let (disk, _) = broadcast::channel(16);
    let config = Config {
        file: args.file.clone(),
        include: args.include.clone(),
        size: args.size,
        engine: args.backend.unwrap_or_else(Kind::best),
    };
    let _watcher = watch(&config.file, disk.clone());
    let shared = Arc::new(Shared {
        config,
        token: token(),
        hosts: [format!("127.0.0.1:{port}"), format!("localhost:{port}")],
        disk,
    });
    let url = format!("http://127.0.0.1:{port}/?token={}", shared.token);
    super::to_stdout(format_args!("tcasm edit: {} at {url}\n", args.file.display()))?;
    if !args.no_open {
        open_browser(&url);
    }
    // The page's own links carry the token, which every request needs.
    let html = include_str!("page/index.html").replace("__TOKEN__", &shared.token);
    let app = Router::new()
        .route("/", get(move || async move { page("text/html; charset=utf-8", html) }))
        .route(
            "/editor.js",
            get(|| async { page("text/javascript; charset=utf-8", include_str!("page/editor.js")) }),
        )
        .route(
            "/editor.css",
            get(|| async { page("text/css; charset=utf-8", include_str!("page/editor.css")) }),
        )
        .route("/ws", get(websocket))
        .fallback(|| async { (StatusCode::NOT_FOUND, "not found") })
        .layer(middleware::from_fn_with_state(Arc::clone(&shared), guard))
        .with_state(shared);
    // Small messages go out at once: a scrub's answer is latency, not throughput.
    let listener = axum::serve::ListenerExt::tap_io(listener, |tcp| {
        let _ = tcp.set_nodelay(true);
    });
    axum::serve(listener, app).await.map_err(fail)
}

/// One of the page's files, never cached, allowed to reach only this server.
fn page(kind: &'static str, body: impl Into<String>) -> Response {
    let policy =
        "default-src 'self'; connect-src 'self' ws://127.0.0.1:* ws://localhost:*; img-src 'self' data:";
    (
        [
            (header::CONTENT_TYPE, kind),
            (header::CACHE_CONTROL, "no-store"),
            (header::CONTENT_SECURITY_POLICY, policy),
            (header::REFERRER_POLICY, "no-referrer"),
        ],
        body.into(),
    )
        .into_response()
}

/// Refuses every request without the token, to another host name, or from another
/// origin, saying why.
async fn guard(State(s): State<Arc<Shared>>, request: Request, next: Next) -> Response {
    match refusal(&s, request.headers(), request.uri().query()) {
        Some(reason) => (StatusCode::FORBIDDEN, reason).into_response(),
        None => next.run(request).await,
    }
}

/// Why a request is refused, if it is.
fn refusal(s: &Shared, headers: &HeaderMap, query: Option<&str>) -> Option<&'static str> {
    let text = |name| headers.get(name).and_then(|v| v.to_str().ok());
    let host = text(header::HOST)?;
    if !s.hosts.iter().any(|h| h == host) {
        return Some("refused: the Host header must name this server on the loopback address");
    }
    let websocket = text(header::UPGRADE).is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
    match text(header::ORIGIN) {
        Some(origin) if !s.hosts.iter().any(|h| origin.strip_prefix("http://") == Some(h.as_str())) => {
            return Some("refused: the request comes from another origin");
        }
        None if websocket => return Some("refused: a WebSocket needs the Origin header"),
        _ => {}
    }
    let token = query.into_iter().flat_map(|q| q.split('&')).find_map(|kv| kv.strip_prefix("token="));
    match token {
        Some(t) if same_secret(t.as_bytes(), s.token.as_bytes()) => None,
        _ => Some("refused: the URL needs the token tcasm edit printed"),
    }
}

/// Compares two secrets in a time that does not depend on where they differ.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// A random token of 128 bits, in hex: from the operating system's generator where it has
/// one, else from the standard library's randomly keyed hasher.
fn token() -> String {
    use std::hash::{BuildHasher, Hasher};
    let mut bytes = [0u8; 16];
    let read =
        std::fs::File::open("/dev/urandom").and_then(|mut f| std::io::Read::read_exact(&mut f, &mut bytes));
    if read.is_err() {
        for (i, chunk) in bytes.chunks_mut(8).enumerate() {
            let mut h = std::collections::hash_map::RandomState::new().build_hasher();
            h.write_usize(i);
            h.write_u128(
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .unwrap_or_default()
                    .as_nanos(),
            );
            chunk.copy_from_slice(&h.finish().to_le_bytes());
        }
    }
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Opens `url` in the user's browser, where one is found; says so where none is.
fn open_browser(url: &str) {
    let commands: &[&[&str]] = if cfg!(target_os = "macos") {
        &[&["open"]]
    } else if cfg!(windows) {
        &[&["cmd", "/c", "start", ""]]
    } else {
        &[&["xdg-open"], &["sensible-browser"]]
    };
    let from_env = std::env::var("BROWSER").ok();
    let env_command = from_env.as_deref().map(|b| vec![b]);
    for command in env_command.iter().map(Vec::as_slice).chain(commands.iter().copied()) {
        let Some((program, args)) = command.split_first() else { continue };
        let spawned = std::process::Command::new(program)
            .args(args)
            .arg(url)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn();
        if spawned.is_ok() {
            return;
        }
    }
    eprintln!("tcasm edit: no browser found; open the URL above");
}

/// Watches the file's folder (editors often save by renaming a new file over the old) and
/// tells `disk` when the file changes. None where the system cannot watch it: the editor
/// then works without picking up outside saves, and says so.
fn watch(file: &std::path::Path, disk: broadcast::Sender<()>) -> Option<notify::RecommendedWatcher> {
    use notify::Watcher;
    let name = file.file_name()?.to_os_string();
    let folder = match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let handler = move |event: notify::Result<notify::Event>| {
        if let Ok(event) = event {
            if event.paths.iter().any(|p| p.file_name() == Some(name.as_os_str())) {
                let _ = disk.send(());
            }
        }
    };
    let watcher = notify::recommended_watcher(handler).and_then(|mut w| {
        w.watch(&folder, notify::RecursiveMode::NonRecursive)?;
        Ok(w)
    });
    match watcher {
        Ok(w) => Some(w),
        Err(e) => {
            eprintln!(
                "tcasm edit: cannot watch `{}` for changes ({e}); saves from other editors are not picked up",
                folder.display()
            );
            None
        }
    }
}

async fn websocket(State(s): State<Arc<Shared>>, upgrade: WebSocketUpgrade) -> Response {
    upgrade.max_message_size(1 << 22).on_upgrade(move |socket| connection(socket, s))
}

/// What a session's thread is given.
#[derive(Debug)]
enum Incoming {
    Page(String),
    Disk,
}

/// One page's WebSocket: its messages to the session's thread, the session's answers back.
async fn connection(mut socket: WebSocket, shared: Arc<Shared>) {
    let (to_session, from_page) = mpsc::channel();
    let (to_page, mut answers) = tokio::sync::mpsc::unbounded_channel();
    let mut disk = shared.disk.subscribe();
    let config = shared.config.clone();
    let spawned = std::thread::Builder::new()
        .name("edit-session".into())
        .spawn(move || serve_session(config, from_page, to_page));
    if spawned.is_err() {
        return;
    }
    loop {
        tokio::select! {
            message = socket.recv() => match message {
                Some(Ok(Message::Text(text))) => {
                    if to_session.send(Incoming::Page(text.to_string())).is_err() {
                        break;
                    }
                }
                Some(Ok(Message::Binary(_))) => {
                    let refusal = json!({ "type": "error", "reason": "messages are JSON text, not binary" });
                    if socket.send(Message::Text(refusal.to_string().into())).await.is_err() {
                        break;
                    }
                }
                Some(Ok(Message::Close(_))) | Some(Err(_)) | None => break,
                Some(Ok(_)) => {}
            },
            answer = answers.recv() => {
                let message = match answer {
                    Some(Out::Json(j)) => Message::Text(j.to_string().into()),
                    Some(Out::Frame(bytes)) => Message::Binary(bytes.into()),
                    None => break,
                };
                if socket.send(message).await.is_err() {
                    break;
                }
            }
            changed = disk.recv() => {
                if changed.is_ok() || matches!(changed, Err(broadcast::error::RecvError::Lagged(_))) {
                    let _ = to_session.send(Incoming::Disk);
                }
            }
        }
    }
}

/// A message to a session, read.
#[derive(Debug)]
enum Read {
    /// The page drew a picture.
    Drawn,
    /// A message of the page.
    Page(Json),
    /// A message that is not JSON: refused with this reason.
    Malformed(String),
    /// The file changed on disk.
    Disk,
}

impl Read {
    fn of(m: Incoming) -> Read {
        match m {
            Incoming::Disk => Read::Disk,
            Incoming::Page(text) => match serde_json::from_str::<Json>(&text) {
                Ok(j) if j.get("type").and_then(Json::as_str) == Some("drawn") => Read::Drawn,
                Ok(j) => Read::Page(j),
                Err(e) => Read::Malformed(format!("malformed message: {e}")),
            },
        }
    }

    /// What the message asks for, as later messages supersede it.
    fn kind(&self) -> Option<&str> {
        match self {
            Read::Page(j) => j.get("type").and_then(Json::as_str),
            Read::Disk => Some("disk"),
            Read::Drawn | Read::Malformed(_) => None,
        }
    }
}

/// A session's thread: each burst of messages handled, what a later message in it
/// supersedes skipped.
fn serve_session(
    config: Config,
    from_page: mpsc::Receiver<Incoming>,
    to_page: tokio::sync::mpsc::UnboundedSender<Out>,
) {
    let send = |outs: Vec<Out>| outs.into_iter().all(|o| to_page.send(o).is_ok());
    let mut session = match Session::open(config) {
        Ok(s) => s,
        Err(reason) => {
            send(vec![Out::Json(json!({ "type": "error", "reason": reason }))]);
            return;
        }
    };
    if !send(session.hello()) {
        return;
    }
    // Pictures sent that the page has not said it drew: while one is, the next waits and
    // the messages meanwhile gather into one burst (a page drawing slower than it scrubs
    // sees the latest value, not a queue of stale pictures). A page that never says so is
    // waited for half a second a picture. (Two in flight, on two cores shared with the
    // browser, doubled the latency: docs/perf.md.)
    const IN_FLIGHT: usize = 1;
    let mut undrawn = 0usize;
    while let Ok(first) = from_page.recv() {
        let mut burst: Vec<Read> = std::iter::once(first).chain(from_page.try_iter()).map(Read::of).collect();
        let deadline = std::time::Instant::now() + std::time::Duration::from_millis(500);
        loop {
            undrawn = undrawn.saturating_sub(burst.iter().filter(|m| matches!(m, Read::Drawn)).count());
            burst.retain(|m| !matches!(m, Read::Drawn));
            if undrawn < IN_FLIGHT || burst.is_empty() {
                break;
            }
            match from_page.recv_timeout(deadline.saturating_duration_since(std::time::Instant::now())) {
                Ok(m) => burst.push(Read::of(m)),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    undrawn = 0;
                    break;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => return,
            }
        }
        for (i, m) in burst.iter().enumerate() {
            let superseded = burst[i + 1..].iter().any(|later| match (m.kind(), later.kind()) {
                (Some("edit"), Some("edit" | "save" | "revert")) => true,
                (Some(a), Some(b)) => a == b && matches!(a, "time" | "disk" | "orbit"),
                _ => false,
            });
            if superseded {
                continue;
            }
            let outs = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match m {
                Read::Page(message) => session.handle(message),
                Read::Disk => Ok(session.disk_changed()),
                Read::Malformed(reason) => Err(reason.clone()),
                Read::Drawn => Ok(Vec::new()),
            }));
            let outs = match outs {
                Ok(Ok(outs)) => outs,
                Ok(Err(reason)) => vec![Out::Json(json!({ "type": "error", "reason": reason }))],
                Err(_) => vec![Out::Json(
                    json!({ "type": "error", "reason": "internal error; the session goes on" }),
                )],
            };
            undrawn += outs.iter().filter(|o| matches!(o, Out::Frame(_))).count();
            if !send(outs) {
                return;
            }
        }
    }
}
