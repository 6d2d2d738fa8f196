//! The language server over its protocol: the `tcasm lsp` binary spoken to over standard
//! input and output, and the server in-process for a long randomized edit sequence.

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

fn stdlib() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../stdlib").canonicalize().expect("stdlib")
}

fn url(path: &Path) -> String {
    lsp_types::Url::from_file_path(path).expect("absolute path").to_string()
}

/// A client of `tcasm lsp` over pipes.
struct Client {
    child: Child,
    input: ChildStdin,
    output: BufReader<ChildStdout>,
    next: i64,
    /// Notifications received while waiting for responses.
    notes: Vec<Value>,
}

impl Client {
    fn start() -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_tcasm"))
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("tcasm lsp starts");
        let input = child.stdin.take().expect("stdin");
        let output = BufReader::new(child.stdout.take().expect("stdout"));
        let mut c = Client { child, input, output, next: 1, notes: Vec::new() };
        let caps = c.request(
            "initialize",
            json!({ "processId": null, "rootUri": null, "capabilities": {
                "general": { "positionEncodings": ["utf-16"] } } }),
        );
        assert_eq!(caps["capabilities"]["positionEncoding"], "utf-16");
        assert_eq!(caps["serverInfo"]["name"], "tcasm");
        c.notify("initialized", json!({}));
        c
    }

    fn send(&mut self, msg: Value) {
        let body = msg.to_string();
        write!(self.input, "Content-Length: {}\r\n\r\n{body}", body.len()).expect("write");
        self.input.flush().expect("flush");
    }

    fn read(&mut self) -> Value {
        let mut len = None;
        loop {
            let mut line = String::new();
            assert!(self.output.read_line(&mut line).expect("read") > 0, "the server closed its output");
            let line = line.trim_end();
            if line.is_empty() {
                break;
            }
            if let Some(n) = line.strip_prefix("Content-Length: ") {
                len = Some(n.parse::<usize>().expect("length"));
            }
        }
        let mut body = vec![0; len.expect("a Content-Length header")];
        self.output.read_exact(&mut body).expect("body");
        serde_json::from_slice(&body).expect("JSON")
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    /// Sends a request and returns its result (failing on an error response).
    fn request(&mut self, method: &str, params: Value) -> Value {
        let id = self.next;
        self.next += 1;
        self.send(json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        loop {
            let m = self.read();
            if m.get("id") == Some(&json!(id)) {
                assert!(m.get("error").is_none(), "{method} failed: {m}");
                return m["result"].clone();
            }
            self.notes.push(m);
        }
    }

    /// The diagnostics last published for `uri` (after a request, so that every change
    /// before it is analysed).
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        self.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": uri } }));
        let last = self
            .notes
            .iter()
            .rev()
            .find(|n| n["method"] == "textDocument/publishDiagnostics" && n["params"]["uri"] == uri)
            .expect("diagnostics were published");
        last["params"]["diagnostics"].as_array().expect("a list").clone()
    }

    fn open(&mut self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri, "languageId": "tcode", "version": 1, "text": text } }),
        );
    }

    fn at(&mut self, method: &str, uri: &str, line: u32, character: u32) -> Value {
        let mut params =
            json!({ "textDocument": { "uri": uri }, "position": { "line": line, "character": character } });
        if method == "textDocument/references" {
            params["context"] = json!({ "includeDeclaration": true });
        }
        self.request(method, params)
    }

    fn stop(mut self) {
        self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        let status = self.child.wait().expect("exit");
        assert!(status.success(), "the server exited with {status}");
    }
}

fn brick() -> (PathBuf, String) {
    let path = stdlib().join("brick.tc");
    let text = std::fs::read_to_string(&path).expect("brick.tc");
    (path, text)
}

/// The line and column of the first `needle` in `text` (ASCII).
fn find(text: &str, needle: &str) -> (u32, u32) {
    let i = text.find(needle).unwrap_or_else(|| panic!("`{needle}` in the text"));
    let line = text[..i].matches('\n').count();
    let col = i - text[..i].rfind('\n').map_or(0, |j| j + 1);
    (line as u32, col as u32)
}

#[test]
fn a_malformed_message_is_answered_and_the_session_goes_on() {
    let mut c = Client::start();
    // Not JSON: nothing to answer, so the client is told in a log message.
    let junk = "{\"jsonrpc\": \"2.0\", \"id\": 41, \"method\"";
    write!(c.input, "Content-Length: {}\r\n\r\n{junk}", junk.len()).expect("write");
    // JSON with an id but neither a method nor a result: an error answer with that id.
    c.send(json!({ "jsonrpc": "2.0", "id": 42, "params": 3 }));
    let log = c.read();
    assert_eq!(log["method"], "window/logMessage", "{log}");
    assert!(log["params"]["message"].as_str().is_some_and(|m| m.contains("not JSON")), "{log}");
    let refused = c.read();
    assert_eq!(refused["id"], 42, "{refused}");
    assert_eq!(refused["error"]["code"], -32600, "{refused}");
    // The session goes on: diagnostics as before, then a clean shutdown.
    let uri = url(&std::env::temp_dir().join("tcasm-lsp-malformed.tc"));
    c.open(&uri, "set A; 1\ncopy D_Red, B\n");
    assert_eq!(c.diagnostics(&uri).len(), 1);
    c.stop();
}

#[test]
fn a_client_that_leaves_without_exit_ends_the_server_with_an_error() {
    // (The message names the cause: `transport`'s own tests read it.)
    let c = Client::start();
    drop(c.input);
    let out = c.child.wait_with_output().expect("the server ends");
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn diagnostics_appear_and_clear() {
    let mut c = Client::start();
    let dir = std::env::temp_dir();
    let uri = url(&dir.join("tcasm-lsp-diag.tc"));
    c.open(&uri, "set A; 1\ncopy D_Red, B\n");
    let d = c.diagnostics(&uri);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0]["severity"], 1);
    assert!(d[0]["message"].as_str().unwrap().contains("undefined register `B`"), "{d:?}");
    assert_eq!(d[0]["range"]["start"], json!({ "line": 1, "character": 12 }));
    // Fix it by an incremental change: `B` becomes `A`.
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 2 }, "contentChanges": [
            { "range": { "start": { "line": 1, "character": 12 }, "end": { "line": 1, "character": 13 } }, "text": "A" } ] }),
    );
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());
    c.stop();
}

#[test]
fn errors_in_macro_bodies_point_at_the_call() {
    let mut c = Client::start();
    let dir = std::env::temp_dir().join(format!("tcasm-lsp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("lib.tc"), "macro bad dst\n    copy dst, Q\nendmacro\n").unwrap();
    let uri = url(&dir.join("main.tc"));
    c.open(&uri, "include \"lib.tc\"\nbad D_Red\n");
    let d = c.diagnostics(&uri);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0]["range"]["start"]["line"], 1, "at the call: {d:?}");
    let related = d[0]["relatedInformation"].as_array().expect("related information");
    assert!(
        related.iter().any(|r| r["location"]["uri"].as_str().unwrap().ends_with("lib.tc")
            && r["location"]["range"]["start"]["line"] == 1),
        "{related:?}"
    );
    // A deleted include is a diagnostic at the include, not a crash.
    std::fs::remove_file(dir.join("lib.tc")).unwrap();
    c.notify("textDocument/didSave", json!({ "textDocument": { "uri": uri } }));
    let d = c.diagnostics(&uri);
    assert!(d.iter().any(|x| x["message"].as_str().unwrap().contains("cannot read `lib.tc`")), "{d:?}");
    std::fs::remove_dir_all(&dir).ok();
    c.stop();
}

#[test]
fn hovers_completion_and_navigation() {
    let mut c = Client::start();
    let (path, text) = brick();
    let uri = url(&path);
    c.open(&uri, &text);
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());

    let (l, col) = find(&text, "swave MX");
    let h = c.at("textDocument/hover", &uri, l, col + 1);
    let value = h["contents"]["value"].as_str().unwrap();
    assert!(value.contains("swave DEST, X, WIDTH; PHASE, FREQ, DUTY"), "{value}");

    let (l, col) = find(&text, "mul Y, V");
    let h = c.at("textDocument/hover", &uri, l, col + 7);
    let value = h["contents"]["value"].as_str().unwrap();
    assert!(value.contains("input register") && value.contains("texture coordinate v"), "{value}");
    let h = c.at("textDocument/hover", &uri, l, col + 4);
    let value = h["contents"]["value"].as_str().unwrap();
    assert!(value.contains("scratch register") && value.contains("written here:"), "{value}");
    let (l, col) = find(&text, "floor R, Y");
    let h = c.at("textDocument/hover", &uri, l, col + 9);
    let value = h["contents"]["value"].as_str().unwrap();
    assert!(value.contains("holds here:") && value.contains("bits"), "{value}");

    let (l, col) = find(&text, "0.02, 1, 0.94");
    let h = c.at("textDocument/hover", &uri, l, col + 1);
    let value = h["contents"]["value"].as_str().unwrap();
    assert!(
        value.contains("`0.02` is `0.0200042724609375`, the nearest value")
            && value.contains("`PHASE` of `swave`"),
        "{value}"
    );

    let (l, col) = find(&text, "; courses\n");
    let h = c.at("textDocument/hover", &uri, l, col + 3);
    let value = h["contents"]["value"].as_str().unwrap();
    assert!(value.contains("param courses = 4.0") && value.contains("rows of bricks"), "{value}");

    let (l, col) = find(&text, "include");
    let h = c.at("textDocument/hover", &uri, l, col + 10);
    assert!(h["contents"]["value"].as_str().unwrap().contains("macros.tc"));

    // Completion: T-codes at the start of a line, registers after the head, parameters
    // after `;`.
    let labels = |v: &Value| -> Vec<String> {
        v.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap().to_string()).collect()
    };
    let (l, _) = find(&text, "floor R, Y");
    let items = c.at("textDocument/completion", &uri, l, 0);
    let got = labels(&items);
    assert!(got.contains(&"fnoise".to_string()) && got.contains(&"cxor".to_string()), "{got:?}");
    let items = c.at("textDocument/completion", &uri, l, 6);
    let got = labels(&items);
    assert!(got.contains(&"D_Red".to_string()) && got.contains(&"WX".to_string()), "{got:?}");
    assert!(!got.contains(&"courses".to_string()));
    let (l, col) = find(&text, "; courses\n");
    let items = c.at("textDocument/completion", &uri, l, col + 2);
    assert!(labels(&items).contains(&"courses".to_string()));

    // Definition and references of a parameter, and of a scratch register.
    let (l, col) = find(&text, "; bricks\n");
    let def = c.at("textDocument/definition", &uri, l, col + 3);
    assert_eq!(def["uri"], uri);
    assert_eq!(def["range"]["start"], json!({ "line": find(&text, "bricks =").0, "character": 6 }));
    let refs = c.at("textDocument/references", &uri, l, col + 3);
    assert_eq!(refs.as_array().unwrap().len(), 3, "{refs}");
    let (l, col) = find(&text, "lerp D_Red, M,");
    let def = c.at("textDocument/definition", &uri, l, col + 12);
    assert_eq!(def["range"]["start"], json!({ "line": find(&text, "mul M, MX").0, "character": 4 }));

    // Definition into an included file.
    let (l, col) = find(&text, "include");
    let def = c.at("textDocument/definition", &uri, l, col + 10);
    assert!(def["uri"].as_str().unwrap().ends_with("macros.tc"), "{def}");
    c.stop();
}

#[test]
fn symbols_tokens_formatting_fixes_and_hints() {
    let mut c = Client::start();
    let macros = stdlib().join("macros.tc");
    let uri = url(&macros);
    let text = std::fs::read_to_string(&macros).unwrap();
    c.open(&uri, &text);
    let syms = c.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": uri } }));
    let names: Vec<&str> = syms.as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert!(names.contains(&"cxor") && names.contains(&"ramp"), "{names:?}");
    let cxor = syms.as_array().unwrap().iter().find(|s| s["name"] == "cxor").unwrap();
    let kids: Vec<&str> =
        cxor["children"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(kids, ["dst", "a", "b", "t"]);

    let toks = c.request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": uri } }));
    let data = toks["data"].as_array().unwrap();
    assert!(data.len() > 50 && data.len() % 5 == 0);
    // The first token is the first line's comment (type 9), the whole line.
    assert_eq!(
        data[..5],
        [json!(0), json!(0), json!(text.lines().next().unwrap().len()), json!(9), json!(0)]
    );

    // The stdlib is laid out canonically: nothing to format.
    let edits = c.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    assert_eq!(edits, json!([]));

    let dir = std::env::temp_dir();
    let uri = url(&dir.join("tcasm-lsp-fix.tc"));
    c.open(&uri, "set  R;0.5\ncopy D_Red,R\ncopy D_green, R\ncopy D_Blue, d_red\n");
    let edits = c.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    assert_eq!(edits.as_array().unwrap().len(), 2, "{edits}");
    assert_eq!(edits[0]["newText"], "set R; 0.5\n");
    let d = c.diagnostics(&uri);
    let undefined = d.iter().find(|x| x["message"].as_str().unwrap().contains("d_red")).expect("the error");
    let actions = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": uri }, "range": undefined["range"], "context": { "diagnostics": [undefined] } }),
    );
    let a = &actions.as_array().unwrap()[0];
    assert_eq!(a["kind"], "quickfix");
    assert_eq!(a["edit"]["changes"][&uri][0]["newText"], "D_Red");
    let green = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": uri }, "range": { "start": { "line": 2, "character": 6 }, "end": { "line": 2, "character": 6 } }, "context": { "diagnostics": [] } }),
    );
    assert_eq!(green[0]["edit"]["changes"][&uri][0]["newText"], "D_Green", "{green}");

    // Inlay hints: bits per line, and Pixel-Planes cycles where the backend is built.
    let (path, text) = brick();
    let uri = url(&path);
    c.open(&uri, &text);
    let hints = c.request(
        "textDocument/inlayHint",
        json!({ "textDocument": { "uri": uri }, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 99, "character": 0 } } }),
    );
    let hints = hints.as_array().unwrap();
    let (l, col) = find(&text, "floor R, Y");
    let h = hints.iter().find(|h| h["position"]["line"] == l).expect("a hint on the floor line");
    assert_eq!(h["position"]["character"], col + 10);
    let label = h["label"].as_str().unwrap();
    assert!(label.ends_with("bits") || label.contains("bits ·"), "{label}");
    // Every line that computes per pixel costs cycles; `set` lines become literals.
    #[cfg(feature = "pp5")]
    {
        assert!(label.contains("cycles"), "{label}");
        let costed = hints.iter().filter(|h| h["label"].as_str().unwrap().contains("cycles")).count();
        assert!(costed >= 20, "{hints:?}");
    }
    c.stop();
}

#[test]
fn rename_and_highlights() {
    let mut c = Client::start();
    let dir = std::env::temp_dir().join(format!("tcasm-lsp-rename-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(stdlib().join("macros.tc"), dir.join("macros.tc")).unwrap();
    let uri = url(&dir.join("r.tc"));
    let text =
        "include \"macros.tc\"\nparam k = 2\nmul A, U; k\ncxor B, A, V\ncopy D_Red, B\ncopy D_Green, A\n";
    c.open(&uri, text);
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());
    let (l, col) = find(text, "mul A");
    let highlights = c.at("textDocument/documentHighlight", &uri, l, col + 4);
    assert_eq!(highlights.as_array().unwrap().len(), 3, "{highlights}");
    let range = c.at("textDocument/prepareRename", &uri, l, col + 4);
    assert_eq!(range["start"], json!({ "line": 2, "character": 4 }));
    let edit = c.request(
        "textDocument/rename",
        json!({ "textDocument": { "uri": uri }, "position": { "line": l, "character": col + 4 }, "newName": "Mix" }),
    );
    let edits = edit["changes"][&uri].as_array().unwrap();
    assert_eq!(edits.len(), 3, "{edit}");
    assert!(edits.iter().all(|e| e["newText"] == "Mix"));
    // A taken name, a register, a macro from another file: refused with a reason.
    let refused = |c: &mut Client, line: u32, character: u32, name: &str| -> String {
        c.send(json!({ "jsonrpc": "2.0", "id": 777, "method": "textDocument/rename", "params": {
            "textDocument": { "uri": uri }, "position": { "line": line, "character": character }, "newName": name } }));
        loop {
            let m = c.read();
            if m.get("id") == Some(&json!(777)) {
                return m["error"]["message"].as_str().expect("an error").to_string();
            }
        }
    };
    assert!(refused(&mut c, l, col + 4, "B").contains("already a name"));
    assert!(refused(&mut c, l, col + 4, "D_Blue").contains("machine register"));
    let (cl, ccol) = find(text, "cxor");
    assert!(refused(&mut c, cl, ccol + 1, "xor2").contains("macros.tc"));
    std::fs::remove_dir_all(&dir).ok();
    c.stop();
}

#[test]
fn garbage_and_unknown_requests_do_not_stop_it() {
    let mut c = Client::start();
    let uri = url(&std::env::temp_dir().join("tcasm-lsp-garbage.tc"));
    let garbage: String =
        (0..4000u32).map(|i| char::from_u32((i * 7919) % 0x2FF + 1).unwrap_or('x')).collect();
    c.open(&uri, &garbage);
    let d = c.diagnostics(&uri);
    assert!(!d.is_empty());
    c.send(json!({ "jsonrpc": "2.0", "id": 999, "method": "tcasm/unknown", "params": {} }));
    let m = c.read();
    let m = if m.get("id").is_some() { m } else { c.read() };
    assert_eq!(m["error"]["code"], -32601);
    // A long file answers every request promptly (nothing quadratic in its length).
    let long_uri = url(&std::env::temp_dir().join("tcasm-lsp-long.tc"));
    let mut long = String::from("set A; 0.5\n");
    for i in 0..5000 {
        long += &format!("add A, A, U   # line {i}\n");
    }
    long += "copy D_Red, A\n";
    let started = std::time::Instant::now();
    c.open(&long_uri, &long);
    assert_eq!(c.diagnostics(&long_uri), Vec::<Value>::new());
    let doc = json!({ "uri": long_uri });
    let all = json!({ "start": { "line": 0, "character": 0 }, "end": { "line": 6000, "character": 0 } });
    let hints = c.request("textDocument/inlayHint", json!({ "textDocument": doc, "range": all }));
    assert!(hints.as_array().unwrap().len() >= 5000);
    let toks = c.request("textDocument/semanticTokens/full", json!({ "textDocument": doc }));
    assert!(toks["data"].as_array().unwrap().len() >= 5 * 20_000);
    c.request(
        "textDocument/formatting",
        json!({ "textDocument": doc, "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    c.at("textDocument/references", &long_uri, 2500, 4);
    assert!(started.elapsed().as_secs() < 60, "{:?} for a 5,000-line file", started.elapsed());
    // Requests for a document that is not open answer null.
    let h = c.at("textDocument/hover", "file:///nowhere.tc", 0, 0);
    assert_eq!(h, Value::Null);
    c.stop();
}

/// A tiny deterministic generator (xorshift), so a failure repeats.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// 10,000 random insertions and deletions across the stdlib, each followed by a request
/// of some kind, through the server in-process: no response is an error, every one is
/// well formed, and the server's text stays the client's.
#[test]
fn random_edit_sequences() {
    use lsp_server::{Connection, Message, Notification, Request, RequestId};
    let edits: usize = std::env::var("LSP_EDITS").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let (server, client) = Connection::memory();
    let thread =
        std::thread::spawn(move || tcasm::driver::lsp::serve(&server, Vec::new()).map_err(|e| e.to_string()));
    let mut id = 0;
    let mut request = |client: &Connection, method: &str, params: Value| -> Value {
        id += 1;
        client
            .sender
            .send(Message::Request(Request::new(RequestId::from(id), method.into(), params)))
            .unwrap();
        loop {
            match client.receiver.recv().expect("a response") {
                Message::Response(r) => {
                    assert!(r.error.is_none(), "{method}: {:?}", r.error);
                    return r.result.unwrap_or(Value::Null);
                }
                Message::Notification(n) => {
                    let p: lsp_types::PublishDiagnosticsParams =
                        serde_json::from_value(n.params).expect("well formed");
                    assert!(p.diagnostics.iter().all(|d| d.range.start <= d.range.end));
                }
                Message::Request(_) => {}
            }
        }
    };
    request(&client, "initialize", json!({ "capabilities": {} }));
    client.sender.send(Message::Notification(Notification::new("initialized".into(), json!({})))).unwrap();
    let files: Vec<PathBuf> = std::fs::read_dir(stdlib())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "tc"))
        .collect();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let pieces = [
        "mul ",
        ", ",
        "; ",
        "\n",
        "D_Red",
        "0.5",
        "#",
        "\"",
        "macro m a\n",
        "endmacro",
        "include \"macros.tc\"\n",
        "if_lt U; 0.5\n",
        "é",
        "\u{1F600}",
        "param p = 1\n",
        "\r",
    ];
    let per_file = edits / files.len() + 1;
    let mut done = 0;
    for (k, path) in files.iter().enumerate() {
        let uri = url(path);
        let mut text = std::fs::read_to_string(path).unwrap();
        client
            .sender
            .send(Message::Notification(Notification::new(
                "textDocument/didOpen".into(),
                json!({ "textDocument": { "uri": uri, "languageId": "tcode", "version": 1, "text": text } }),
            )))
            .unwrap();
        for e in 0..per_file.min(edits - done) {
            // A position as the client counts it (UTF-16), from a character boundary.
            let bounds: Vec<usize> = text.char_indices().map(|(i, _)| i).chain([text.len()]).collect();
            let a = bounds[rng.below(bounds.len())];
            let b = if rng.below(2) == 0 { a } else { bounds[rng.below(bounds.len())].max(a).min(a + 40) };
            let b = *bounds.iter().find(|&&x| x >= b).unwrap();
            let insert = if rng.below(3) == 0 { "" } else { pieces[rng.below(pieces.len())] };
            let pos = |text: &str, i: usize| {
                let line = text[..i].matches('\n').count();
                let start = text[..i].rfind('\n').map_or(0, |j| j + 1);
                json!({ "line": line, "character": text[start..i].encode_utf16().count() })
            };
            let range = json!({ "start": pos(&text, a), "end": pos(&text, b) });
            text.replace_range(a..b, insert);
            client
                .sender
                .send(Message::Notification(Notification::new(
                    "textDocument/didChange".into(),
                    json!({ "textDocument": { "uri": uri, "version": e + 2 }, "contentChanges": [{ "range": range, "text": insert }] }),
                )))
                .unwrap();
            let doc = json!({ "uri": uri });
            let mut at = bounds[rng.below(bounds.len())].min(text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            let at = pos(&text, at);
            let at = json!({ "line": at["line"], "character": at["character"] });
            match e % 8 {
                0 => {
                    let r = request(
                        &client,
                        "textDocument/hover",
                        json!({ "textDocument": doc, "position": at }),
                    );
                    let _: Option<lsp_types::Hover> = serde_json::from_value(r).expect("hover");
                }
                1 => {
                    let r = request(
                        &client,
                        "textDocument/completion",
                        json!({ "textDocument": doc, "position": at }),
                    );
                    let _: Option<lsp_types::CompletionResponse> =
                        serde_json::from_value(r).expect("completion");
                }
                2 => {
                    let r =
                        request(&client, "textDocument/semanticTokens/full", json!({ "textDocument": doc }));
                    let _: Option<lsp_types::SemanticTokensResult> =
                        serde_json::from_value(r).expect("tokens");
                }
                3 => {
                    let r = request(&client, "textDocument/documentSymbol", json!({ "textDocument": doc }));
                    let _: Option<lsp_types::DocumentSymbolResponse> =
                        serde_json::from_value(r).expect("symbols");
                }
                4 => {
                    let r = request(
                        &client,
                        "textDocument/formatting",
                        json!({ "textDocument": doc, "options": { "tabSize": 4, "insertSpaces": true } }),
                    );
                    let _: Option<Vec<lsp_types::TextEdit>> = serde_json::from_value(r).expect("edits");
                }
                5 => {
                    let r = request(
                        &client,
                        "textDocument/references",
                        json!({ "textDocument": doc, "position": at, "context": { "includeDeclaration": true } }),
                    );
                    let _: Option<Vec<lsp_types::Location>> = serde_json::from_value(r).expect("references");
                }
                6 => {
                    let r = request(
                        &client,
                        "textDocument/codeAction",
                        json!({ "textDocument": doc, "range": { "start": at, "end": at }, "context": { "diagnostics": [] } }),
                    );
                    let _: Option<lsp_types::CodeActionResponse> =
                        serde_json::from_value(r).expect("actions");
                }
                _ => {
                    let r = request(
                        &client,
                        "textDocument/inlayHint",
                        json!({ "textDocument": doc, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 999, "character": 0 } } }),
                    );
                    let _: Option<Vec<lsp_types::InlayHint>> = serde_json::from_value(r).expect("hints");
                }
            }
            done += 1;
        }
        // The server's text is the client's: its formatting edits, applied to the client's
        // text, give the client's text formatted.
        let r = request(
            &client,
            "textDocument/formatting",
            json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
        );
        let edits: Vec<lsp_types::TextEdit> = serde_json::from_value(r).expect("edits");
        let mut formatted = text.clone();
        for e in edits.iter().rev() {
            tcasm::driver::lsp::text::apply(
                &mut formatted,
                Some(e.range),
                &e.new_text,
                tcasm::driver::lsp::text::Encoding::Utf16,
            );
        }
        assert_eq!(formatted, tcasm::ide::format::format(&text), "file {k}: {}", path.display());
    }
    assert_eq!(done, edits);
    request(&client, "shutdown", Value::Null);
    client.sender.send(Message::Notification(Notification::new("exit".into(), Value::Null))).unwrap();
    thread.join().expect("the server thread").expect("the server ends cleanly");
}

/// The end-to-end tests through pytest-lsp (`tests/client/test_lsp.py`), a client that is
/// not ours, against this build's binary. They need Python with pytest-lsp
/// (`python3 -m pip install pytest-lsp`; CI installs it).
#[test]
fn pytest_lsp_client() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new("python3")
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/client"])
        .current_dir(dir)
        .env("TCASM", env!("CARGO_BIN_EXE_tcasm"))
        .output()
        .expect("python3 runs (the end-to-end tests need Python 3 with pytest-lsp)");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(
        !text.contains("No module named pytest") && !text.contains("No module named 'pytest_lsp'"),
        "pytest-lsp is not installed: `python3 -m pip install pytest-lsp`\n{text}"
    );
    assert!(out.status.success(), "{text}");
    assert!(text.contains(" passed"), "{text}");
}
