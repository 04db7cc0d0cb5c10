//! `descent lsp` driven as an editor drives it: the binary spawned, real JSON-RPC messages with
//! `Content-Length` framing on its stdin, every answer read back from its stdout and asserted.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

use serde_json::{json, Value};

/// How long any one answer may take before the test fails (not a performance bound: it keeps
/// a hung server from hanging the test).
const WAIT: Duration = Duration::from_secs(60);

struct Client {
    child: Child,
    stdin: ChildStdin,
    messages: Receiver<Value>,
    next_id: i64,
}

impl Client {
    fn start() -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_descent"))
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start descent lsp");
        let stdin = child.stdin.take().expect("stdin");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            loop {
                let mut length = None;
                loop {
                    let mut line = String::new();
                    if r.read_line(&mut line).unwrap_or(0) == 0 {
                        return;
                    }
                    let line = line.trim_end();
                    if line.is_empty() {
                        break;
                    }
                    if let Some(n) = line.strip_prefix("Content-Length: ") {
                        length = n.parse::<usize>().ok();
                    }
                }
                let mut body = vec![0; length.expect("a Content-Length header")];
                if r.read_exact(&mut body).is_err() {
                    return;
                }
                let value: Value = serde_json::from_slice(&body).expect("the server sends JSON");
                if tx.send(value).is_err() {
                    return;
                }
            }
        });
        Client {
            child,
            stdin,
            messages: rx,
            next_id: 0,
        }
    }

    fn send_raw(&mut self, body: &[u8]) {
        write!(self.stdin, "Content-Length: {}\r\n\r\n", body.len()).expect("write");
        self.stdin.write_all(body).expect("write");
        self.stdin.flush().expect("flush");
    }

    fn send(&mut self, message: Value) {
        self.send_raw(message.to_string().as_bytes());
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    /// Sends a request and returns its response (notifications before it are dropped).
    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        self.send(json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        self.response(json!(id))
    }

    fn next(&self) -> Value {
        match self.messages.recv_timeout(WAIT) {
            Ok(m) => m,
            Err(RecvTimeoutError::Timeout) => panic!("no message from the server in {WAIT:?}"),
            Err(RecvTimeoutError::Disconnected) => panic!("the server closed its stdout"),
        }
    }

    fn response(&self, id: Value) -> Value {
        loop {
            let m = self.next();
            if m.get("method").is_none() && m["id"] == id {
                assert_eq!(m["jsonrpc"], "2.0");
                return m;
            }
        }
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&self, uri: &str) -> Vec<Value> {
        loop {
            let m = self.next();
            if m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri {
                return m["params"]["diagnostics"]
                    .as_array()
                    .expect("an array")
                    .clone();
            }
        }
    }

    fn initialize(&mut self) -> Value {
        let r = self.request(
            "initialize",
            json!({ "processId": null, "rootUri": null, "capabilities": {} }),
        );
        self.notify("initialized", json!({}));
        r
    }

    fn open(&mut self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": {
                "uri": uri, "languageId": "descent", "version": 1, "text": text } }),
        );
    }

    fn change(&mut self, uri: &str, version: i32, text: &str) {
        self.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri, "version": version },
                    "contentChanges": [{ "text": text }] }),
        );
    }

    /// `shutdown`, `exit`, and the exit code.
    fn stop(mut self) -> i32 {
        let r = self.request("shutdown", Value::Null);
        assert_eq!(r["result"], Value::Null, "{r}");
        self.notify("exit", Value::Null);
        let status = self.child.wait().expect("wait");
        status.code().expect("exited")
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace")
        .to_path_buf()
}

fn uri(path: &Path) -> String {
    let text = path.to_str().expect("UTF-8 path");
    assert!(
        text.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/-._+".contains(&b)),
        "{text} needs percent-encoding"
    );
    format!("file://{text}")
}

/// The LSP position (line, UTF-16 column) of byte `offset`, counted here independently of the
/// server.
fn position(text: &str, offset: usize) -> Value {
    let before = &text[..offset];
    let line = before.matches('\n').count();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let character = text[start..offset].encode_utf16().count();
    json!({ "line": line, "character": character })
}

fn nth_offset(text: &str, needle: &str, n: usize) -> usize {
    text.match_indices(needle)
        .nth(n)
        .unwrap_or_else(|| panic!("`{needle}` #{n} in the text"))
        .0
}

/// Applies LSP text edits (non-overlapping) to `text`.
fn apply(text: &str, edits: &[Value]) -> String {
    let offset = |p: &Value| -> usize {
        let line = p["line"].as_u64().expect("line") as usize;
        let character = p["character"].as_u64().expect("character") as usize;
        let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
        let mut units = 0;
        for (i, c) in text[start..].char_indices() {
            if units >= character || c == '\n' {
                return start + i;
            }
            units += c.len_utf16();
        }
        text.len()
    };
    let mut edits: Vec<(usize, usize, String)> = edits
        .iter()
        .map(|e| {
            (
                offset(&e["range"]["start"]),
                offset(&e["range"]["end"]),
                e["newText"].as_str().expect("newText").to_string(),
            )
        })
        .collect();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_string();
    for (lo, hi, new) in edits {
        out.replace_range(lo..hi, &new);
    }
    out
}

fn labels(items: &Value) -> Vec<String> {
    items
        .as_array()
        .expect("completion items")
        .iter()
        .map(|i| i["label"].as_str().expect("label").to_string())
        .collect()
}

#[test]
fn an_editing_session_on_quickstart() {
    let path = workspace().join("missions/quickstart.descent");
    let text = std::fs::read_to_string(&path).expect("quickstart");
    let quickstart = uri(&path);
    let mut c = Client::start();

    let init = c.initialize();
    let caps = &init["result"]["capabilities"];
    assert_eq!(caps["textDocumentSync"], 1, "full sync: {init}");
    for cap in [
        "hoverProvider",
        "definitionProvider",
        "documentSymbolProvider",
        "documentFormattingProvider",
        "completionProvider",
        "codeActionProvider",
    ] {
        assert!(!caps[cap].is_null(), "{cap} in {init}");
    }

    // A clean file: no diagnostics.
    c.open(&quickstart, &text);
    assert_eq!(c.diagnostics(&quickstart), Vec::<Value>::new());

    // A misspelled field: E0203 with the suggestion, on the misspelled name, pointing back at
    // the vehicle; and a quick fix that replaces it.
    let broken = text.replacen("Lander.thrust_max", "Lander.thrust_mx", 1);
    c.change(&quickstart, 2, &broken);
    let diags = c.diagnostics(&quickstart);
    assert_eq!(diags.len(), 1, "{diags:?}");
    let d = &diags[0];
    assert_eq!(d["code"], "E0203");
    assert_eq!(d["severity"], 1);
    let message = d["message"].as_str().expect("message");
    assert!(message.contains("no field `thrust_mx`"), "{message}");
    assert!(
        message.contains("help: did you mean `thrust_max`?"),
        "{message}"
    );
    let at = nth_offset(&broken, "thrust_mx", 0);
    assert_eq!(d["range"]["start"], position(&broken, at));
    assert_eq!(d["range"]["end"], position(&broken, at + "thrust_mx".len()));
    let related = &d["relatedInformation"][0];
    assert_eq!(related["location"]["uri"], quickstart.as_str());
    let lander = nth_offset(&broken, "Lander", 0);
    assert_eq!(
        related["location"]["range"]["start"],
        position(&broken, lander)
    );

    let actions = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": quickstart }, "range": d["range"],
                "context": { "diagnostics": [d] } }),
    );
    let action = &actions["result"][0];
    assert_eq!(action["kind"], "quickfix", "{actions}");
    let edits = action["edit"]["changes"][quickstart.as_str()]
        .as_array()
        .expect("edits")
        .clone();
    assert_eq!(apply(&broken, &edits), text, "the fix restores the file");

    // Fixed again: the diagnostics are cleared.
    c.change(&quickstart, 3, &text);
    assert_eq!(c.diagnostics(&quickstart), Vec::<Value>::new());

    // Hover on `Lander.thrust_max`: type, unit and value. 6 engines × 0.8 × 3100 N × cos 27°
    // (Açıkmeşe & Ploen 2007) = 13258.18 N, to the 6 digits shown.
    let use_at = nth_offset(&text, "Lander.thrust_max", 0) + "Lander.".len() + 3;
    let hover = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quickstart }, "position": position(&text, use_at) }),
    );
    let shown = hover["result"]["contents"]["value"]
        .as_str()
        .expect("markdown");
    assert!(shown.contains("thrust_max: scalar [N] = "), "{shown}");
    assert!(shown.contains("field of vehicle `Lander`"), "{shown}");
    let value: f64 = shown
        .split("= ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .expect("a number");
    let expected = 6.0 * 0.8 * 3100.0 * (27.0f64).to_radians().cos();
    assert!((value - expected).abs() <= 0.05, "{value} vs {expected}");

    // Hover on the vehicle: its doc comment.
    let vehicle_use = nth_offset(&text, "Lander.alpha", 0);
    let hover = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quickstart }, "position": position(&text, vehicle_use) }),
    );
    let shown = hover["result"]["contents"]["value"]
        .as_str()
        .expect("markdown");
    assert!(shown.contains("vehicle Lander"), "{shown}");
    assert!(shown.contains("MSL-class descent stage"), "{shown}");

    // Definition of a field use: the field's line in the vehicle.
    let def = c.request(
        "textDocument/definition",
        json!({ "textDocument": { "uri": quickstart }, "position": position(&text, use_at) }),
    );
    let field_def = nth_offset(&text, "thrust_max =", 0);
    assert_eq!(def["result"]["uri"], quickstart.as_str(), "{def}");
    assert_eq!(def["result"]["range"]["start"], position(&text, field_def));

    // Completion after `Lander.`: exactly the vehicle's fields.
    let after_dot = nth_offset(&text, "Lander.thrust_max", 0) + "Lander.".len();
    let items = c.request(
        "textDocument/completion",
        json!({ "textDocument": { "uri": quickstart }, "position": position(&text, after_dot) }),
    );
    let mut got = labels(&items["result"]);
    got.sort();
    let mut fields = vec![
        "wet_mass",
        "dry_mass",
        "engines",
        "engine_thrust",
        "cant",
        "isp",
        "thrust_min",
        "thrust_max",
        "alpha",
    ];
    fields.sort();
    assert_eq!(got, fields);

    // Completion inside `subject to`: the model's states and controls, the file's items, the
    // prelude's defs and the built-ins.
    let in_constraints = nth_offset(&text, "glide_slope(r", 0);
    let items = c.request(
        "textDocument/completion",
        json!({ "textDocument": { "uri": quickstart },
                "position": position(&text, in_constraints) }),
    );
    let got = labels(&items["result"]);
    for name in [
        "r",
        "v",
        "m",
        "T",
        "r0",
        "g_e",
        "Lander",
        "Mars",
        "glide_slope",
        "norm",
        "tf",
    ] {
        assert!(got.iter().any(|g| g == name), "`{name}` in {got:?}");
    }

    // The outline: the items, with the vehicle's fields under it.
    let symbols = c.request(
        "textDocument/documentSymbol",
        json!({ "textDocument": { "uri": quickstart } }),
    );
    let names: Vec<&str> = symbols["result"]
        .as_array()
        .expect("symbols")
        .iter()
        .map(|s| s["name"].as_str().expect("name"))
        .collect();
    assert_eq!(names, ["g_e", "Mars", "Lander", "Fig7"]);
    assert_eq!(
        symbols["result"][2]["children"].as_array().map(Vec::len),
        Some(9)
    );

    // Formatting: what `descent fmt` writes, and then nothing more to do.
    let unformatted = text.replace("    wet_mass = 1905 kg", "  wet_mass   =   1905 kg");
    c.change(&quickstart, 4, &unformatted);
    let edits = c.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": quickstart },
                "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    let edits = edits["result"].as_array().expect("edits").clone();
    let formatted = apply(&unformatted, &edits);
    let dir = std::env::temp_dir().join(format!("descent-lsp-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let copy = dir.join("q.descent");
    std::fs::write(&copy, &unformatted).expect("write");
    let fmt = Command::new(env!("CARGO_BIN_EXE_descent"))
        .arg("fmt")
        .arg(&copy)
        .status()
        .expect("descent fmt");
    assert!(fmt.success());
    assert_eq!(formatted, std::fs::read_to_string(&copy).expect("read"));
    let _ = std::fs::remove_dir_all(&dir);
    c.change(&quickstart, 5, &formatted);
    let again = c.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": quickstart },
                "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    assert_eq!(again["result"], json!([]), "idempotent: {again}");

    // Bad input never stops the server.
    c.send_raw(b"{this is not json");
    let parse_error = c.response(Value::Null);
    assert_eq!(parse_error["error"]["code"], -32700, "{parse_error}");
    c.send(json!({ "jsonrpc": "2.0", "id": 999, "params": {} }));
    let invalid = c.response(json!(999));
    assert_eq!(invalid["error"]["code"], -32600, "{invalid}");
    let unknown = c.request("textDocument/noSuchThing", json!({}));
    assert_eq!(unknown["error"]["code"], -32601, "{unknown}");
    let bad_params = c.request("textDocument/hover", json!({ "position": 3 }));
    assert_eq!(bad_params["error"]["code"], -32602, "{bad_params}");
    let far = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quickstart },
                "position": { "line": 100000, "character": 5 } }),
    );
    assert_eq!(far["result"], Value::Null, "{far}");
    let past_line_end = c.request(
        "textDocument/completion",
        json!({ "textDocument": { "uri": quickstart },
                "position": { "line": 0, "character": 100000 } }),
    );
    assert!(past_line_end["result"].is_array(), "{past_line_end}");
    let not_open = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": "file:///nowhere/x.descent" },
                "position": { "line": 0, "character": 0 } }),
    );
    assert!(not_open["error"]["code"].is_i64(), "{not_open}");
    // Still answering (the document is the formatted text now).
    let at = nth_offset(&formatted, "Lander.thrust_max", 0) + "Lander.".len() + 3;
    let hover = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quickstart }, "position": position(&formatted, at) }),
    );
    assert!(hover["result"]["contents"]["value"].is_string(), "{hover}");

    assert_eq!(c.stop(), 0, "exit after shutdown is success");
}

#[test]
fn definitions_and_diagnostics_across_imports() {
    // Go to definition of `MSL` in Fig. 7 lands in missions/lib/mars.descent.
    let fig7 = workspace().join("missions/acikmese2007_fig7.descent");
    let mars = workspace().join("missions/lib/mars.descent");
    let text = std::fs::read_to_string(&fig7).expect("fig7");
    let lib = std::fs::read_to_string(&mars).expect("mars");
    let mut c = Client::start();
    c.initialize();
    c.open(&uri(&fig7), &text);
    assert_eq!(c.diagnostics(&uri(&fig7)), Vec::<Value>::new());
    let msl_use = text.match_indices("MSL.").next().expect("a use of MSL").0;
    let def = c.request(
        "textDocument/definition",
        json!({ "textDocument": { "uri": uri(&fig7) }, "position": position(&text, msl_use + 1) }),
    );
    assert_eq!(def["result"]["uri"], uri(&mars), "{def}");
    let msl_def = nth_offset(&lib, "vehicle MSL", 0) + "vehicle ".len();
    assert_eq!(def["result"]["range"]["start"], position(&lib, msl_def));
    assert_eq!(def["result"]["range"]["end"], position(&lib, msl_def + 3));

    // An import with an error: its diagnostics are published for the imported file; a file
    // deleted while open goes on being checked from the editor's text.
    let dir = std::env::temp_dir().join(format!("descent-lsp-imports-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let main = dir.join("main.descent");
    let part = dir.join("part.descent");
    let main_text = "import \"part.descent\"\n\nconst twice = 2 * base\n";
    std::fs::write(&main, main_text).expect("write");
    std::fs::write(&part, "const base = 3 m\nconst bad = 1 m + 1 s\n").expect("write");
    c.open(&uri(&main), main_text);
    let in_part = c.diagnostics(&uri(&part));
    assert_eq!(in_part.len(), 1, "{in_part:?}");
    assert_eq!(in_part[0]["code"], "E0301", "{in_part:?}");
    assert_eq!(in_part[0]["range"]["start"]["line"], 1);

    std::fs::write(&part, "const base = 3 m\n").expect("write");
    std::fs::remove_file(&main).expect("delete main");
    c.change(&uri(&main), 2, main_text);
    let cleared = c.diagnostics(&uri(&part));
    assert_eq!(cleared, Vec::<Value>::new(), "cleared once fixed");
    let use_at = nth_offset(main_text, "base", 0);
    let hover = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": uri(&main) }, "position": position(main_text, use_at) }),
    );
    let shown = hover["result"]["contents"]["value"]
        .as_str()
        .expect("hover");
    assert!(shown.contains("const base: scalar [m] = 3 m"), "{shown}");
    assert!(shown.contains("part.descent"), "{shown}");

    // The import itself deleted: E0204 on the import, in the open file.
    std::fs::remove_file(&part).expect("delete part");
    c.change(&uri(&main), 3, main_text);
    let diags = c.diagnostics(&uri(&main));
    assert!(diags.iter().any(|d| d["code"] == "E0204"), "{diags:?}");
    let _ = std::fs::remove_dir_all(&dir);

    assert_eq!(c.stop(), 0);
}

/// The locations of a `textDocument/references` answer as (uri, start, end), sorted.
fn locations(answer: &Value) -> Vec<(String, Value, Value)> {
    let mut out: Vec<(String, Value, Value)> = answer["result"]
        .as_array()
        .unwrap_or_else(|| panic!("an array of locations: {answer}"))
        .iter()
        .map(|l| {
            (
                l["uri"].as_str().expect("uri").to_string(),
                l["range"]["start"].clone(),
                l["range"]["end"].clone(),
            )
        })
        .collect();
    out.sort_by_key(|l| format!("{l:?}"));
    out
}

/// Every occurrence of the word `name` in `text` (not inside a longer name, nor in a `//`
/// comment) as a location, found here by text search, independently of the server's
/// resolution.
fn occurrences(uri: &str, text: &str, name: &str) -> Vec<(String, Value, Value)> {
    let is_name = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(name)
        .filter(|(i, _)| {
            let before = text[..*i].chars().next_back();
            let after = text[i + name.len()..].chars().next();
            let line_start = text[..*i].rfind('\n').map_or(0, |n| n + 1);
            let in_comment = text[line_start..*i].contains("//");
            !before.is_some_and(is_name) && !after.is_some_and(is_name) && !in_comment
        })
        .map(|(i, _)| {
            (
                uri.to_string(),
                position(text, i),
                position(text, i + name.len()),
            )
        })
        .collect()
}

#[test]
fn references_across_imports_fields_and_locals() {
    let fig7 = workspace().join("missions/acikmese2007_fig7.descent");
    let mars = workspace().join("missions/lib/mars.descent");
    let text = std::fs::read_to_string(&fig7).expect("fig7");
    let lib = std::fs::read_to_string(&mars).expect("mars");
    let mut c = Client::start();
    let init = c.initialize();
    assert_eq!(init["result"]["capabilities"]["referencesProvider"], true);
    c.open(&uri(&fig7), &text);
    assert_eq!(c.diagnostics(&uri(&fig7)), Vec::<Value>::new());
    let references = |c: &mut Client, file: &Path, text: &str, offset: usize, decl: bool| {
        c.request(
            "textDocument/references",
            json!({
                "textDocument": { "uri": uri(file) },
                "position": position(text, offset),
                "context": { "includeDeclaration": decl },
            }),
        )
    };

    // `MSL` from a use in Fig. 7: every use in Fig. 7 (ten, in two missions, counted by text
    // search) and its definition in lib/mars.descent (not the doc comment's "MSL-class").
    let msl_use = nth_offset(&text, "MSL.", 3);
    let uses = occurrences(&uri(&fig7), &text, "MSL");
    assert_eq!(uses.len(), 10);
    let msl_def = nth_offset(&lib, "vehicle MSL", 0) + "vehicle ".len();
    let mut expected = uses.clone();
    expected.push((
        uri(&mars),
        position(&lib, msl_def),
        position(&lib, msl_def + 3),
    ));
    expected.sort_by_key(|l| format!("{l:?}"));
    let all = references(&mut c, &fig7, &text, msl_use + 1, true);
    assert_eq!(locations(&all), expected, "{all}");
    // Without the declaration: the uses only.
    let mut only_uses = uses;
    only_uses.sort_by_key(|l| format!("{l:?}"));
    let no_decl = references(&mut c, &fig7, &text, msl_use + 1, false);
    assert_eq!(locations(&no_decl), only_uses, "{no_decl}");

    // A field from its definition in the imported file: its uses in that file (earlier
    // fields used by later ones) and none elsewhere.
    c.open(&uri(&mars), &lib);
    assert_eq!(c.diagnostics(&uri(&mars)), Vec::<Value>::new());
    let msl_body = &lib[msl_def..lib[msl_def..].find('}').expect("MSL's end") + msl_def];
    let engines_def = msl_def + msl_body.find("engines =").expect("engines");
    let mut expected = occurrences(&uri(&mars), msl_body, "engines");
    let mut found = locations(&references(&mut c, &mars, &lib, engines_def, true));
    // `occurrences` counted within MSL's body: shift to the file's positions.
    let body_line = lib[..msl_def].matches('\n').count() as u64;
    for l in &mut expected {
        for p in [&mut l.1, &mut l.2] {
            p["line"] = json!(p["line"].as_u64().expect("line") + body_line);
        }
    }
    expected.sort_by_key(|l| format!("{l:?}"));
    found.sort_by_key(|l| format!("{l:?}"));
    assert_eq!(expected.len(), 3, "the definition and two uses");
    assert_eq!(found, expected);

    // A mission input: its definition and its one use (`r = r0`); `r` itself, a state of the
    // prelude's `point_mass`, is found at its uses in the mission and in the prelude's
    // read-only copy at its definition and its `der r` (the prelude's other `r`s are
    // `rigid_body`'s and a `def` parameter's).
    let quick = workspace().join("missions/quickstart.descent");
    let qtext = std::fs::read_to_string(&quick).expect("quickstart");
    c.open(&uri(&quick), &qtext);
    assert_eq!(c.diagnostics(&uri(&quick)), Vec::<Value>::new());
    let r0_use = nth_offset(&qtext, "r = r0", 0) + "r = ".len();
    let found = locations(&references(&mut c, &quick, &qtext, r0_use, true));
    let mut expected = occurrences(&uri(&quick), &qtext, "r0");
    expected.sort_by_key(|l| format!("{l:?}"));
    assert_eq!(expected.len(), 2);
    assert_eq!(found, expected);
    let r_use = nth_offset(&qtext, "r = r0", 0);
    let found = locations(&references(&mut c, &quick, &qtext, r_use, true));
    let (in_prelude, found): (Vec<_>, Vec<_>) = found.into_iter().partition(|l| l.0 != uri(&quick));
    let prelude =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/prelude.descent"))
            .expect("prelude");
    let at = |needle: &str, into: usize| {
        let o = nth_offset(&prelude, needle, 0) + into;
        (position(&prelude, o), position(&prelude, o + 1))
    };
    let in_prelude: Vec<(Value, Value)> = in_prelude
        .into_iter()
        .map(|l| {
            assert!(l.0.ends_with("/prelude.descent"), "{l:?}");
            (l.1, l.2)
        })
        .collect();
    assert_eq!(
        in_prelude,
        [at("state r: vec3[m]", 6), at("der r = v", 4)],
        "in the prelude"
    );
    assert!(!found.is_empty());
    assert!(
        found.contains(&(
            uri(&quick),
            position(&qtext, r_use),
            position(&qtext, r_use + 1)
        )),
        "{found:?}"
    );

    // Nothing at the position: a null result, not an error.
    let none = references(&mut c, &fig7, &text, 0, true);
    assert_eq!(none["result"], Value::Null, "{none}");
    assert_eq!(c.stop(), 0);
}

#[test]
fn completion_of_units_and_setting_keys() {
    let path = workspace().join("missions/quickstart.descent");
    let original = std::fs::read_to_string(&path).expect("quickstart");
    // The unit table of LANGUAGE.md §2 (docs/language.md, "Units").
    let mut table: Vec<&str> =
        "m km cm mm ft s ms min h kg N kN lbf Pa kPa bar mbar J W Hz rad deg %"
            .split(' ')
            .collect();
    table.sort();
    // A horizon key being typed, an empty `convexify successive` block and a solver block.
    let text = original
        .replacen("    horizon {\n", "    horizon {\n        no\n", 1)
        .replacen(
            "    convexify lossless",
            "    convexify successive {\n        \n    }\n    solver { max_iter = 50\n        tol\n    }",
            1,
        )
        + "\nmodel extra {\n    state q: vec3[km/";
    let quick = uri(&path);
    let mut c = Client::start();
    c.initialize();
    c.open(&quick, &text);
    let mut complete = |offset: usize| -> Value {
        let r = c.request(
            "textDocument/completion",
            json!({ "textDocument": { "uri": quick }, "position": position(&text, offset) }),
        );
        r["result"].clone()
    };
    let sorted = |items: &Value| {
        let mut l = labels(items);
        l.sort();
        l
    };

    // After a number: the unit table, nothing else (`1905 k|g`).
    let wet = nth_offset(&text, "1905 kg", 0) + "1905 k".len();
    let units = complete(wet);
    assert_eq!(sorted(&units), table, "{units}");
    let kn = units
        .as_array()
        .expect("items")
        .iter()
        .find(|i| i["label"] == "kN")
        .expect("kN");
    assert_eq!(kn["detail"], "force: 1000 N");
    assert_eq!(kn["kind"], 11, "CompletionItemKind::UNIT");
    // Inside a compound unit (`9.807 m/|s^2`), after a vector literal (`[0, 0, 0] |m`), right
    // after the space.
    let per = nth_offset(&text, "9.807 m/s^2", 0) + "9.807 m/".len();
    assert_eq!(sorted(&complete(per)), table);
    let vector = nth_offset(&text, "[0, 0, 0] m/s", 0) + "[0, 0, 0] ".len();
    assert_eq!(sorted(&complete(vector)), table);
    // In a type being written at the end of the file (`vec3[km/|`).
    assert_eq!(sorted(&complete(text.len())), table);
    // Not after an operator or a name: the names in scope (`engines * |0.3`, `r = |r0`).
    let product = nth_offset(&text, "engines * 0.3", 0) + "engines * ".len();
    let names = labels(&complete(product));
    assert!(names.contains(&"engines".to_string()), "{names:?}");
    assert!(!names.contains(&"kN".to_string()), "{names:?}");
    let input = nth_offset(&text, "r = r0", 0) + "r = ".len();
    let names = labels(&complete(input));
    assert!(names.contains(&"r0".to_string()), "{names:?}");
    assert!(!names.contains(&"kg".to_string()), "{names:?}");

    // Keys: the horizon's (docs/language.md, `horizon`), also while the line does not parse,
    // but those already written in the block (`step`, `time`, below the cursor).
    let horizon = nth_offset(&text, "        no\n", 0) + "        no".len();
    let keys = complete(horizon);
    assert_eq!(sorted(&keys), ["method", "nodes"], "{keys}");
    assert_eq!(keys[0]["detail"], "horizon setting");
    let successive = nth_offset(&text, "convexify successive {\n        ", 0)
        + "convexify successive {\n        ".len();
    assert_eq!(
        sorted(&complete(successive)),
        ["iterations", "tolerance", "trust_region", "virtual_control"]
    );
    let solver = nth_offset(&text, "        tol\n", 0) + "        tol".len();
    let keys = sorted(&complete(solver));
    assert!(!keys.contains(&"max_iter".to_string()), "written: {keys:?}");
    for key in ["time_limit", "tol_gap_abs", "tol_feas", "verbose"] {
        assert!(keys.contains(&key.to_string()), "{key} in {keys:?}");
    }
    assert!(!keys.contains(&"step".to_string()), "{keys:?}");
    // Not at a key's place (a value) nor in another block: no keys.
    let value = nth_offset(&text, "step = 1 s", 0) + "step = ".len();
    assert!(!labels(&complete(value)).contains(&"nodes".to_string()));
    let initial = nth_offset(&text, "        v = v0", 0);
    assert!(!labels(&complete(initial)).contains(&"step".to_string()));
    assert_eq!(c.stop(), 0);
}

#[test]
fn exit_without_shutdown_is_an_error_and_requests_before_initialize_are_refused() {
    let mut c = Client::start();
    let early = c.request("textDocument/hover", json!({}));
    assert_eq!(early["error"]["code"], -32002, "{early}");
    c.initialize();
    c.notify("exit", Value::Null);
    let status = c.child.wait().expect("wait");
    assert_eq!(status.code(), Some(1));
}

/// Neovim's own LSP client (headless, `tests/nvim/lsp_client.lua`) against the server: the
/// diagnostics arrive on open (none) and on a change (E0203 with the suggestion and its quick
/// fix), clear when fixed, and a hover shows the unit and value. Skipped when `nvim` is not
/// installed (Debian: `apt-get install neovim`, 0.7 or later).
#[test]
fn neovim_headless_sees_diagnostics_a_quick_fix_and_a_hover() {
    let has_nvim = Command::new("nvim")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !has_nvim {
        println!("skipped: `nvim` is not installed");
        return;
    }
    let dir = std::env::temp_dir().join(format!("descent-lsp-nvim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("quickstart.descent");
    std::fs::copy(workspace().join("missions/quickstart.descent"), &file).expect("copy");
    let out = dir.join("out.txt");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/nvim/lsp_client.lua");
    let mut child = Command::new("nvim")
        .args(["--headless", "--clean", "-u", "NONE", "-c"])
        .arg(format!("luafile {}", script.display()))
        .env("DESCENT_BIN", env!("CARGO_BIN_EXE_descent"))
        .env("DESCENT_FILE", &file)
        .env("DESCENT_OUT", &out)
        .env(
            "DESCENT_FIG7",
            workspace().join("missions/acikmese2007_fig7.descent"),
        )
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .expect("start nvim");
    // The script gives up after 30 s per wait; past two minutes nvim itself is stuck.
    let mut waited = Duration::ZERO;
    while child.try_wait().expect("wait").is_none() {
        assert!(waited < Duration::from_secs(120), "nvim did not finish");
        std::thread::sleep(Duration::from_millis(100));
        waited += Duration::from_millis(100);
    }
    let results = std::fs::read_to_string(&out).expect("the script's results");
    let _ = std::fs::remove_dir_all(&dir);
    let get = |key: &str| -> Vec<&str> {
        results
            .lines()
            .filter_map(|l| l.strip_prefix(key)?.strip_prefix('\t'))
            .collect()
    };
    assert_eq!(get("error"), Vec::<&str>::new(), "{results}");
    assert_eq!(get("open_diagnostics"), ["0"], "{results}");
    let diags = get("diagnostic");
    assert_eq!(diags.len(), 1, "{results}");
    assert!(diags[0].starts_with("E0203 "), "{results}");
    assert!(diags[0].contains("did you mean `thrust_max`?"), "{results}");
    assert_eq!(
        get("action"),
        ["Replace `thrust_mx` with `thrust_max`"],
        "{results}"
    );
    assert_eq!(get("fixed_diagnostics"), ["0"], "{results}");
    let hover = get("hover");
    assert!(
        hover.len() == 1 && hover[0].contains("thrust_max: scalar [N] = 13258.2 N"),
        "{results}"
    );
    // Go to definition on a prelude `def`: its read-only copy, at the definition.
    assert_eq!(get("prelude_file"), ["prelude.descent"], "{results}");
    let line = get("prelude_line");
    assert!(
        line.len() == 1 && line[0].starts_with("def glide_slope("),
        "{results}"
    );
    assert_eq!(get("prelude_readonly"), ["true"], "{results}");
    // Go to definition on `MSL` in Fig. 7: missions/lib/mars.descent, at `vehicle MSL`.
    let mars = workspace().join("missions/lib/mars.descent");
    assert_eq!(
        get("msl_file"),
        [mars.to_str().expect("UTF-8")],
        "{results}"
    );
    let line = get("msl_line");
    assert!(
        line.len() == 1 && line[0].starts_with("vehicle MSL"),
        "{results}"
    );
}

/// Definition on a prelude name opens its read-only copy (a `file:` in the temporary
/// directory), whose text is the prelude's (`descent prelude`, read here from the source);
/// opened, the copy has no diagnostics (its items are the prelude's, not redefinitions) and
/// its names hover.
#[test]
fn definition_on_a_prelude_name_opens_a_read_only_copy() {
    let path = workspace().join("missions/quickstart.descent");
    let text = std::fs::read_to_string(&path).expect("quickstart");
    let prelude_text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/prelude.descent"))
            .expect("prelude");
    let quick = uri(&path);
    let mut c = Client::start();
    c.initialize();
    c.open(&quick, &text);
    let mut definition = |needle: &str, into: usize| -> Value {
        let at = nth_offset(&text, needle, 0) + into;
        let r = c.request(
            "textDocument/definition",
            json!({ "textDocument": { "uri": quick }, "position": position(&text, at) }),
        );
        r["result"].clone()
    };
    let glide = definition("glide_slope(r, 4 deg)", 3);
    let model = definition("model point_mass(", "model po".len());
    let copy_uri = glide["uri"].as_str().expect("a location").to_string();
    assert!(copy_uri.ends_with("/prelude.descent"), "{glide}");
    assert_eq!(model["uri"], copy_uri, "{model}");
    let copy = PathBuf::from(copy_uri.strip_prefix("file://").expect("a file: URI"));
    assert_eq!(
        std::fs::read_to_string(&copy).expect("the copy"),
        prelude_text
    );
    assert!(
        std::fs::metadata(&copy)
            .expect("metadata")
            .permissions()
            .readonly(),
        "the copy is read-only"
    );
    let def = nth_offset(&prelude_text, "def glide_slope", 0) + "def ".len();
    assert_eq!(glide["range"]["start"], position(&prelude_text, def));
    let m = nth_offset(&prelude_text, "model point_mass", 0) + "model ".len();
    assert_eq!(model["range"]["start"], position(&prelude_text, m));

    // The client opens it: no diagnostics, and hover and definition work inside it.
    c.open(&copy_uri, &prelude_text);
    assert_eq!(c.diagnostics(&copy_uri), Vec::<Value>::new());
    let use_of_a = nth_offset(&prelude_text, "der v = a", 0) + "der v = ".len();
    let hover = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": copy_uri }, "position": position(&prelude_text, use_of_a) }),
    );
    let shown = hover["result"]["contents"]["value"]
        .as_str()
        .expect("hover");
    assert!(shown.contains("let a"), "{shown}");
    let inner = c.request(
        "textDocument/definition",
        json!({ "textDocument": { "uri": copy_uri }, "position": position(&prelude_text, use_of_a) }),
    );
    let let_a = nth_offset(&prelude_text, "let a = T / m + g", 0) + "let ".len();
    assert_eq!(inner["result"]["uri"], copy_uri, "{inner}");
    assert_eq!(
        inner["result"]["range"]["start"],
        position(&prelude_text, let_a)
    );
    assert_eq!(c.stop(), 0);
}

/// The semantic tokens of an open document, decoded from the protocol's relative encoding
/// into absolute (line, UTF-16 column, length, type name, modifier names), with the legend the
/// server advertised at `initialize`.
fn semantic_tokens(
    c: &mut Client,
    legend: &Value,
    uri: &str,
) -> Vec<(u64, u64, u64, String, Vec<String>)> {
    let r = c.request(
        "textDocument/semanticTokens/full",
        json!({ "textDocument": { "uri": uri } }),
    );
    let data: Vec<u64> = r["result"]["data"]
        .as_array()
        .unwrap_or_else(|| panic!("token data: {r}"))
        .iter()
        .map(|x| x.as_u64().expect("an unsigned integer"))
        .collect();
    assert_eq!(data.len() % 5, 0, "five integers per token");
    let name = |list: &str, i: u64| {
        legend[list][i as usize]
            .as_str()
            .expect("in the legend")
            .to_string()
    };
    let (mut line, mut column) = (0, 0);
    data.chunks(5)
        .map(|t| {
            if t[0] > 0 {
                column = 0;
            }
            line += t[0];
            column += t[1];
            let modifiers = (0..32)
                .filter(|b| t[4] & (1 << b) != 0)
                .map(|b| name("tokenModifiers", b))
                .collect();
            (line, column, t[2], name("tokenTypes", t[3]), modifiers)
        })
        .collect()
}

#[test]
fn semantic_tokens_of_a_mission_and_of_a_file_with_a_syntax_error() {
    let mut c = Client::start();
    let init = c.initialize();
    let provider = &init["result"]["capabilities"]["semanticTokensProvider"];
    assert_eq!(provider["full"], true, "{provider}");
    let legend = provider["legend"].clone();

    // `𝑥` is 4 bytes and 2 UTF-16 units, `ş` 2 bytes and 1 unit.
    let text = "\
// Açıkmeşe 𝑥: a small landing
const g_e = 9.807 m/s^2
vehicle Lander {
    wet_mass = 1905 kg
    alpha = 1 / (225 s * g_e)
}
mission Small { // 𝑥 then the model's names
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = Lander.alpha)
    input r0 = [2000, 0, 1500] m
    initial {
        r = r0
        m = Lander.wet_mass
    }
    minimize fuel
    subject to {
        norm(T) <= 13000 N
    }
}
";
    let path = std::env::temp_dir().join(format!("tokens-{}.descent", std::process::id()));
    let doc = uri(&path);
    c.open(&doc, text);
    let tokens = semantic_tokens(&mut c, &legend, &doc);

    // Ordered and non-overlapping (each token on one line).
    for w in tokens.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            (a.0, a.1 + a.2) <= (b.0, b.1),
            "{a:?} overlaps or precedes {b:?}"
        );
    }
    let at = |offset: usize| {
        let p = position(text, offset);
        let (line, col) = (
            p["line"].as_u64().unwrap_or(0),
            p["character"].as_u64().unwrap_or(0),
        );
        tokens
            .iter()
            .find(|t| t.0 == line && t.1 == col)
            .unwrap_or_else(|| panic!("a token at byte {offset} ({p}): {tokens:?}"))
            .clone()
    };
    let expect = |word: &str, n: usize, kind: &str, modifiers: &[&str]| {
        let t = at(nth_offset(text, word, n));
        // `r =` and `T)` find a name by what follows it; the token is the name.
        let name = word.trim_end_matches(" =").trim_end_matches(')');
        assert_eq!(
            t.2 as usize,
            name.encode_utf16().count(),
            "{word} #{n}: {t:?}"
        );
        assert_eq!(t.3, kind, "{word} #{n}: {t:?}");
        for m in modifiers {
            assert!(t.4.iter().any(|x| x == m), "{word} #{n} is {m}: {t:?}");
        }
    };
    // Comments: lengths in UTF-16 units, not bytes or chars.
    let first_comment = &text[..text.find('\n').unwrap_or(0)];
    expect(first_comment, 0, "comment", &[]);
    assert_ne!(first_comment.len(), first_comment.encode_utf16().count());
    expect("// 𝑥 then the model's names", 0, "comment", &[]);
    expect("const", 0, "keyword", &[]);
    expect("vehicle", 0, "keyword", &[]);
    expect("mission", 0, "keyword", &[]);
    expect("subject", 0, "keyword", &[]);
    expect("to", 0, "keyword", &[]);
    expect("g_e", 0, "variable", &["declaration", "readonly"]);
    expect("g_e", 1, "variable", &["readonly"]);
    expect("9.807", 0, "number", &[]);
    expect("13000", 0, "number", &[]);
    expect("Lander", 0, "type", &["declaration"]);
    expect("Lander", 1, "type", &[]);
    expect("Small", 0, "type", &["declaration"]);
    expect("wet_mass", 0, "property", &["declaration"]);
    expect("wet_mass", 1, "property", &[]);
    expect("alpha", 2, "property", &[]); // `Lander.alpha`
    expect("point_mass", 0, "type", &["defaultLibrary"]);
    expect("r0", 0, "variable", &["declaration"]);
    expect("r0", 1, "variable", &[]);
    expect("r =", 0, "parameter", &[]); // a state of `point_mass`
    expect("norm", 0, "function", &["defaultLibrary"]);
    expect("T)", 0, "parameter", &[]); // a control
    expect("fuel", 0, "variable", &[]); // an output
    expect("kg", 0, "unit", &[]); // after a literal
    let per = at(nth_offset(text, "m/s^2", 0) + "m/".len()); // each symbol its own token
    assert_eq!((per.2, per.3.as_str()), (1, "unit"), "{per:?}");
    expect("initial", 0, "keyword", &[]); // `initial {`: a contextual keyword
                                          // Nothing inside a comment is a name: `then` in the comment is no keyword.
    let then = at(nth_offset(text, "// 𝑥 then", 0));
    assert_eq!(then.3, "comment");
    assert_eq!(
        tokens.iter().filter(|t| t.0 == then.0).count(),
        3,
        "`mission`, `Small`, the comment"
    );

    // A syntax error: the readable items before and after it still get their tokens.
    // The import's string holds non-ASCII, so the comment after it on the same line has a
    // UTF-16 column that is neither its byte nor its char column.
    let broken = "\
import \"lib/ünï𝑥.descent\" // after a non-ASCII string
const g_e = 9.807 m/s^2
vehicle Lander {
    wet_mass = 1905 kg
    dry_mass = (1505 kg +
}
body Mars {
    gravity = [0, 0, -3.7114] m/s^2
}
";
    c.change(&doc, 2, broken);
    let diagnostics = c.diagnostics(&doc);
    assert!(
        diagnostics
            .iter()
            .any(|d| d["code"].as_str().is_some_and(|s| s.starts_with("E01"))),
        "a syntax error: {diagnostics:?}"
    );
    let tokens = semantic_tokens(&mut c, &legend, &doc);
    let find = |word: &str| {
        let p = position(broken, nth_offset(broken, word, 0));
        tokens
            .iter()
            .find(|t| json!({ "line": t.0, "character": t.1 }) == p)
            .map(|t| t.3.clone())
    };
    assert_eq!(find("import").as_deref(), Some("keyword"));
    assert_eq!(find("\"lib").as_deref(), Some("string"));
    let comment = nth_offset(broken, "// after", 0);
    assert_ne!(broken[..comment].encode_utf16().count(), comment);
    assert_ne!(
        broken[..comment].chars().count(),
        broken[..comment].encode_utf16().count()
    );
    assert_eq!(find("// after").as_deref(), Some("comment"), "{tokens:?}");
    let string = &broken[nth_offset(broken, "\"lib", 0)..comment - 1];
    let string_token = tokens
        .iter()
        .find(|t| t.3 == "string")
        .expect("the import's string");
    assert_eq!(string_token.2 as usize, string.encode_utf16().count());
    assert_eq!(find("g_e").as_deref(), Some("variable"), "{tokens:?}");
    assert_eq!(find("const").as_deref(), Some("keyword"));
    assert_eq!(find("1505").as_deref(), Some("number"));
    assert_eq!(find("Mars").as_deref(), Some("type"), "{tokens:?}");
    assert_eq!(find("gravity").as_deref(), Some("property"), "{tokens:?}");
    assert_eq!(c.stop(), 0);
}

/// The hover text at `needle` #0 (+ `into` bytes) of an open document.
fn hover_text(c: &mut Client, uri: &str, text: &str, needle: &str, into: usize) -> String {
    let at = nth_offset(text, needle, 0) + into;
    let r = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": uri }, "position": position(text, at) }),
    );
    r["result"]["contents"]["value"]
        .as_str()
        .unwrap_or_else(|| panic!("a hover at `{needle}`: {r}"))
        .to_string()
}

/// Hover on a constraint shows its curvature and what the convexification makes of it, as the
/// check's analysis decided. Expected by hand from the papers: under lossless (Açıkmeşe &
/// Ploen 2007) `norm(T) in ρ1 .. ρ2` is nonconvex (its lower bound) and becomes the relaxed
/// thrust bound, the glide slope is a second-order cone, a final mass bound a bound on
/// z = ln m; under successive (Szmuk 2016) `norm(T) <= Gamma` is a cone kept exactly and the
/// pointing bound `altitude(T) >= cos(15°) Γ` is affine.
#[test]
fn hover_on_a_constraint_shows_curvature_and_convexification() {
    let quick_path = workspace().join("missions/quickstart.descent");
    let quick_text = std::fs::read_to_string(&quick_path).expect("quickstart");
    let quick = uri(&quick_path);
    let mut c = Client::start();
    c.initialize();
    c.open(&quick, &quick_text);
    assert_eq!(c.diagnostics(&quick), Vec::<Value>::new());

    // On the comparison's `in` (no name there): the constraint alone.
    let thrust = hover_text(
        &mut c,
        &quick,
        &quick_text,
        "norm(T) in Lander",
        "norm(T) i".len(),
    );
    assert!(thrust.starts_with("**constraint**: nonconvex"), "{thrust}");
    assert!(
        thrust.contains("a convex expression bounded from below"),
        "{thrust}"
    );
    assert!(thrust.contains("lossless bound"), "{thrust}");
    assert!(thrust.contains("ρ1·e^(−z) ≤ σ ≤ ρ2·e^(−z)"), "{thrust}");
    assert!(
        thrust.contains("lossless convexification (as the file says)"),
        "{thrust}"
    );
    // On the built-in `norm` itself: its signature and unit rule from the manual's §5.
    let norm = hover_text(&mut c, &quick, &quick_text, "norm(T) in Lander", 1);
    assert!(
        norm.contains("built-in function: norm(v) → scalar: Euclidean norm (dim of v)"),
        "{norm}"
    );
    // On a name inside it: the name's hover, then the constraint's.
    let on_name = hover_text(
        &mut c,
        &quick,
        &quick_text,
        "norm(T) in Lander",
        "norm(".len(),
    );
    assert!(on_name.contains("control T: vec3[N]"), "{on_name}");
    assert!(
        on_name.contains("**convexified**: lossless bound"),
        "{on_name}"
    );
    // A prelude `def` call: the call site is the constraint.
    let glide = hover_text(
        &mut c,
        &quick,
        &quick_text,
        "glide_slope(r, 4 deg)",
        "glide_slope(r, 4 d".len(),
    );
    assert!(glide.contains("**constraint**: convex"), "{glide}");
    assert!(glide.contains("kept as a cone"), "{glide}");
    let mass = hover_text(
        &mut c,
        &quick,
        &quick_text,
        "m >= Lander.dry_mass",
        "m >".len(),
    );
    assert!(mass.contains("**constraint**: affine"), "{mass}");
    assert!(mass.contains("bound on z = ln m"), "{mass}");
    // Outside every constraint and name: nothing.
    let blank = nth_offset(&quick_text, "    subject to {", 0) + 1;
    let none = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quick }, "position": position(&quick_text, blank) }),
    );
    assert_eq!(none["result"], Value::Null, "{none}");

    let drag_path = workspace().join("missions/szmuk2016_drag.descent");
    let drag_text = std::fs::read_to_string(&drag_path).expect("drag");
    let drag = uri(&drag_path);
    c.open(&drag, &drag_text);
    assert_eq!(c.diagnostics(&drag), Vec::<Value>::new());
    let cone = hover_text(
        &mut c,
        &drag,
        &drag_text,
        "norm(T) <= Gamma",
        "norm(T) <".len(),
    );
    assert!(cone.contains("**constraint**: convex"), "{cone}");
    assert!(
        cone.contains("kept as a cone (exact at every iterate)"),
        "{cone}"
    );
    assert!(
        cone.contains("successive convexification (as the file says)"),
        "{cone}"
    );
    let pointing = hover_text(
        &mut c,
        &drag,
        &drag_text,
        "altitude(T) >= cos",
        "altitude(T) >".len(),
    );
    assert!(pointing.contains("**constraint**: affine"), "{pointing}");
    assert_eq!(c.stop(), 0);
}

/// Inside `model name(`: the model's declared params with their types and units (prelude,
/// LANGUAGE.md §4), but those already written in the call, before or after the cursor.
#[test]
fn completion_of_model_params() {
    let path = workspace().join("missions/quickstart.descent");
    let original = std::fs::read_to_string(&path).expect("quickstart");
    let call = "model point_mass(g = Mars.gravity, alpha = Lander.alpha)";
    assert!(original.contains(call));
    let text = original.replacen(call, "model point_mass(g = Mars.gravity, )", 1)
        + "\nmission Other {\n    model rigid_body(\n        J = [[1, 0, 0], [0, 1, 0], [0, 0, 1]] kg*m^2,\n    ";
    let quick = uri(&path);
    let mut c = Client::start();
    c.initialize();
    c.open(&quick, &text);
    let mut complete = |offset: usize| -> Value {
        let r = c.request(
            "textDocument/completion",
            json!({ "textDocument": { "uri": quick }, "position": position(&text, offset) }),
        );
        r["result"].clone()
    };
    let after_comma = nth_offset(&text, "Mars.gravity, )", 0) + "Mars.gravity, ".len();
    let items = complete(after_comma);
    assert_eq!(labels(&items), ["alpha"], "{items}");
    assert_eq!(items[0]["detail"], "param scalar[s/m]", "{items}");
    // Right after the `(`: `g` is written after the cursor.
    let open = nth_offset(&text, "point_mass(", 0) + "point_mass(".len();
    assert_eq!(labels(&complete(open)), ["alpha"]);
    // A call over several lines, unclosed at the end of the file.
    let mut rigid = labels(&complete(text.len()));
    rigid.sort();
    assert_eq!(rigid, ["alpha", "g", "r_T"], "J is written");
    // A value, not a param's place: names in scope.
    let value = nth_offset(&text, "g = Mars.gravity", 0) + "g = ".len();
    let names = labels(&complete(value));
    assert!(names.contains(&"Mars".to_string()), "{names:?}");
    assert!(!names.contains(&"r_T".to_string()), "{names:?}");
    assert_eq!(c.stop(), 0);
}

/// Bad input never stops the server: besides the malformed bodies, unknown methods and far
/// positions of `an_editing_session_on_quickstart` and the file deleted while open of
/// `definitions_and_diagnostics_across_imports`, a message without `Content-Length` (only it
/// is lost), a body that is JSON but no message (an array: JSON-RPC batches are not LSP), bad
/// notification params, changes and closes of documents that are not open, out-of-range
/// positions and ranges on every position request, a position inside a surrogate pair, and a
/// document that is no `file:`.
#[test]
fn bad_input_never_stops_the_server() {
    let path = workspace().join("missions/quickstart.descent");
    let text = std::fs::read_to_string(&path).expect("quickstart");
    let quick = uri(&path);
    let mut c = Client::start();
    c.initialize();
    c.open(&quick, &text);
    assert_eq!(c.diagnostics(&quick), Vec::<Value>::new());

    // A header without `Content-Length`: an error for it, the next message is answered.
    let lost = json!({ "jsonrpc": "2.0", "id": 77, "method": "shutdown" }).to_string();
    c.stdin
        .write_all(format!("X-Other: 1\r\n\r\n{lost}").as_bytes())
        .expect("write");
    let no_length = c.response(Value::Null);
    assert_eq!(no_length["error"]["code"], -32700, "{no_length}");
    let alive = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quick }, "position": position(&text, 0) }),
    );
    assert!(alive.get("error").is_none(), "{alive}");
    // JSON that is no message.
    c.send_raw(b"[1, 2, 3]");
    let batch = c.response(Value::Null);
    assert_eq!(batch["error"]["code"], -32600, "{batch}");

    // Notifications with bad params, for documents that are not open: logged, no answer.
    c.notify("textDocument/didOpen", json!({ "textDocument": 3 }));
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": "file:///nowhere/a.descent", "version": 2 },
                "contentChanges": [{ "text": "const a = 1 m\n" }] }),
    );
    let _ = c.diagnostics("file:///nowhere/a.descent");
    c.notify(
        "textDocument/didClose",
        json!({ "textDocument": { "uri": "file:///nowhere/never-opened.descent" } }),
    );
    c.notify("textDocument/didChange", json!({ "contentChanges": "x" }));

    // Out-of-range positions and ranges: a null result (or an empty list), never an error.
    let far = json!({ "line": 100000, "character": 3 });
    let at_far = json!({ "textDocument": { "uri": quick }, "position": far });
    for method in [
        "textDocument/hover",
        "textDocument/definition",
        "textDocument/completion",
    ] {
        let r = c.request(method, at_far.clone());
        assert_eq!(r["result"], Value::Null, "{method}: {r}");
    }
    let r = c.request(
        "textDocument/references",
        json!({ "textDocument": { "uri": quick }, "position": far,
                "context": { "includeDeclaration": true } }),
    );
    assert_eq!(r["result"], Value::Null, "{r}");
    let r = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": quick },
                "range": { "start": far, "end": { "line": 200000, "character": 0 } },
                "context": { "diagnostics": [] } }),
    );
    assert_eq!(r["result"], Value::Null, "{r}");
    // A negative line is no position at all: invalid params.
    let r = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quick }, "position": { "line": -1, "character": 0 } }),
    );
    assert_eq!(r["error"]["code"], -32602, "{r}");

    // A position between the two UTF-16 units of `𝑥`, in a document that is no `file:`.
    let untitled = "untitled:Untitled-1";
    let odd = "/// 𝑥 marks the spot\nconst a = 1 m\nconst b = 2 * c\n";
    c.open(untitled, odd);
    let diags = c.diagnostics(untitled);
    assert!(
        diags.iter().any(|d| d["code"] == "E0202"),
        "`c` is undefined: {diags:?}"
    );
    let r = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": untitled }, "position": { "line": 0, "character": 5 } }),
    );
    assert!(r.get("error").is_none(), "{r}");
    let tokens = c.request(
        "textDocument/semanticTokens/full",
        json!({ "textDocument": { "uri": untitled } }),
    );
    assert!(tokens["result"]["data"].is_array(), "{tokens}");

    // Still answering.
    let at = nth_offset(&text, "Lander.thrust_max", 0) + "Lander.".len() + 3;
    let hover = c.request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": quick }, "position": position(&text, at) }),
    );
    assert!(
        hover["result"]["contents"]["value"]
            .as_str()
            .is_some_and(|v| v.contains("13258.2 N")),
        "{hover}"
    );
    assert_eq!(c.stop(), 0);
}
