//! The server's standard input and output: framed JSON-RPC messages (`Content-Length`
//! headers), read and written on threads of their own.
//!
//! lsp-server's own stdio transport ends the session at the first message it cannot parse.
//! This one answers a malformed request that has an id with an `InvalidRequest` error, tells
//! the client of any other malformed message (`window/logMessage`, and standard error), and
//! goes on with the next message; only the end of standard input, or a header it cannot
//! frame, ends it, and then with a cause a user can read.

use crossbeam_channel::{bounded, Sender};
use lsp_server::{Connection, ErrorCode, Message, Notification, RequestId, Response};
use std::io::{self, BufRead, Write};
use std::thread::{self, JoinHandle};

/// Why reading stopped.
#[derive(Debug, thiserror::Error)]
pub enum End {
    /// The client closed standard input without sending `exit`.
    #[error("the client closed standard input without `exit`")]
    Closed,
    /// The stream is not framed as JSON-RPC over LSP's headers, so no later message can be
    /// found in it.
    #[error("standard input is not framed with `Content-Length` headers: {0}")]
    Framing(String),
    #[error("reading standard input: {0}")]
    Io(#[from] io::Error),
}

/// The reader and writer threads of a connection over standard input and output.
#[derive(Debug)]
pub struct Threads {
    reader: JoinHandle<Result<(), End>>,
    writer: JoinHandle<io::Result<()>>,
}

impl Threads {
    /// Waits for both threads: how reading ended (`Ok` after `exit`, or where the server
    /// stopped first), and whether writing failed.
    pub fn join(self) -> Result<(), String> {
        let writer = self.writer.join().map_err(|_| "the writer thread panicked".to_string())?;
        writer.map_err(|e| format!("writing standard output: {e}"))?;
        match self.reader.join() {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(e.to_string()),
            Err(_) => Err("the reader thread panicked".to_string()),
        }
    }
}

/// A connection over this process's standard input and output.
pub fn stdio() -> (Connection, Threads) {
    let (to_writer, from_server) = bounded::<Message>(0);
    let writer = thread::Builder::new()
        .name("tcasm-lsp-writer".into())
        .spawn(move || {
            let mut out = io::stdout().lock();
            from_server.into_iter().try_for_each(|m| m.write(&mut out))
        })
        .expect("a thread for the writer");
    let (to_server, from_reader) = bounded::<Message>(0);
    let replies = to_writer.clone();
    let reader = thread::Builder::new()
        .name("tcasm-lsp-reader".into())
        .spawn(move || read_all(&mut io::stdin().lock(), &to_server, &replies, &mut io::stderr()))
        .expect("a thread for the reader");
    (Connection { sender: to_writer, receiver: from_reader }, Threads { reader, writer })
}

/// Reads messages from `input` and hands each to the server until `exit` (or until the
/// server has gone); answers or reports malformed ones through `replies` and `log`.
pub fn read_all(
    input: &mut impl BufRead,
    server: &Sender<Message>,
    replies: &Sender<Message>,
    log: &mut impl Write,
) -> Result<(), End> {
    loop {
        let Some(body) = read_frame(input)? else { return Err(End::Closed) };
        match parse(&body) {
            Ok(m) => {
                let exit = matches!(&m, Message::Notification(n) if n.method == "exit");
                if server.send(m).is_err() || exit {
                    // The server has stopped, or was told to.
                    return Ok(());
                }
            }
            Err(Refused { answer, reason }) => {
                let _ = writeln!(log, "tcasm lsp: {reason}");
                if replies.send(*answer).is_err() {
                    return Ok(());
                }
            }
        }
    }
}

/// A message that could not be read: what to send back (an error response where there is
/// an id to answer, else a log message), and why.
struct Refused {
    answer: Box<Message>,
    reason: String,
}

/// The message a body holds: a request (a method and an id), a notification (a method
/// alone) or a response (a result or an error); otherwise what to answer.
fn parse(body: &[u8]) -> Result<Message, Refused> {
    let value: serde_json::Value = serde_json::from_slice(body)
        .map_err(|e| log_message(format!("dropped a message that is not JSON: {e}")))?;
    let id = value.get("id").and_then(|id| serde_json::from_value::<RequestId>(id.clone()).ok());
    let has = |field: &str| value.get(field).is_some();
    let text = |e: serde_json::Error| e.to_string();
    let parsed = if has("method") && has("id") {
        serde_json::from_value(value.clone()).map(Message::Request).map_err(text)
    } else if has("method") {
        serde_json::from_value(value.clone()).map(Message::Notification).map_err(text)
    } else if has("result") || has("error") {
        serde_json::from_value(value.clone()).map(Message::Response).map_err(text)
    } else {
        Err("no method, result or error".to_string())
    };
    parsed.map_err(|what| match id {
        Some(id) => {
            let reason = format!("refused a malformed request: {what}");
            let answer = Response::new_err(id, ErrorCode::InvalidRequest as i32, reason.clone());
            Refused { answer: Box::new(Message::Response(answer)), reason }
        }
        None => log_message(format!("dropped a malformed message: {what}")),
    })
}

/// A `window/logMessage` error telling the client `reason`, and the reason.
fn log_message(reason: String) -> Refused {
    let log = Notification::new(
        "window/logMessage".into(),
        serde_json::json!({ "type": 1, "message": format!("tcasm: {reason}") }),
    );
    Refused { answer: Box::new(Message::Notification(log)), reason }
}

/// The body of the next framed message, or `None` at the end of the input.
fn read_frame(input: &mut impl BufRead) -> Result<Option<Vec<u8>>, End> {
    let mut length: Option<usize> = None;
    let mut line = String::new();
    let mut any = false;
    loop {
        line.clear();
        if input.read_line(&mut line)? == 0 {
            return if any { Err(End::Framing("the input ends inside a header".into())) } else { Ok(None) };
        }
        any = true;
        let header = line.trim_end_matches(['\r', '\n']);
        if header.is_empty() {
            break;
        }
        let Some((name, value)) = header.split_once(": ") else {
            return Err(End::Framing(format!("`{}` is not a header", header.escape_debug())));
        };
        if name.eq_ignore_ascii_case("Content-Length") {
            let n = value.trim().parse().map_err(|_| End::Framing(format!("`{value}` is not a length")))?;
            length = Some(n);
        }
    }
    let n = length.ok_or_else(|| End::Framing("a message without `Content-Length`".into()))?;
    if n > 1 << 30 {
        return Err(End::Framing(format!("a message of {n} bytes")));
    }
    let mut body = vec![0; n];
    input.read_exact(&mut body).map_err(|e| match e.kind() {
        io::ErrorKind::UnexpectedEof => End::Framing("the input ends inside a message".into()),
        _ => End::Io(e),
    })?;
    Ok(Some(body))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn framed(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    /// Runs the reader on `input`; returns how it ended, what reached the server, what was
    /// sent back, and what it logged.
    fn read(input: &str) -> (Result<(), End>, Vec<Message>, Vec<Message>, String) {
        let (to_server, server) = crossbeam_channel::unbounded();
        let (to_client, client) = crossbeam_channel::unbounded();
        let mut log = Vec::new();
        let end = read_all(&mut input.as_bytes(), &to_server, &to_client, &mut log);
        (end, server.try_iter().collect(), client.try_iter().collect(), String::from_utf8(log).expect("text"))
    }

    #[test]
    fn a_malformed_message_is_answered_and_the_next_one_read() {
        let input = [
            framed(r#"{"jsonrpc":"2.0","id":7,"method":"#),
            framed(r#"{"jsonrpc":"2.0","id":8,"params":3}"#),
            framed(r#"{"jsonrpc":"2.0","method":"exit"}"#),
        ]
        .concat();
        let (end, server, client, log) = read(&input);
        assert!(end.is_ok(), "{end:?}");
        // Unparseable JSON has no id to answer: a log message. A message with an id that
        // is no request: an error response with that id.
        assert!(
            matches!(&client[0], Message::Notification(n) if n.method == "window/logMessage"),
            "{client:?}"
        );
        assert!(
            matches!(&client[1], Message::Response(r) if r.id == RequestId::from(8)
                && r.error.as_ref().is_some_and(|e| e.code == ErrorCode::InvalidRequest as i32)),
            "{client:?}"
        );
        assert!(matches!(&server[..], [Message::Notification(n)] if n.method == "exit"), "{server:?}");
        assert_eq!(log.lines().count(), 2, "{log}");
    }

    #[test]
    fn the_end_of_input_names_its_cause() {
        let (end, ..) = read(&framed(r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#));
        assert!(matches!(end, Err(End::Closed)), "{end:?}");
        assert_eq!(end.unwrap_err().to_string(), "the client closed standard input without `exit`");
        let (end, ..) = read("Content-Length: 40\r\n\r\n{}");
        assert!(matches!(end, Err(End::Framing(_))), "{end:?}");
        let (end, ..) = read("hello\r\n\r\n");
        assert!(matches!(end, Err(End::Framing(_))), "{end:?}");
    }
}
