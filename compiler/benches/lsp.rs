//! The language server's keystroke: a `didChange` of a generated 1,000-line mission to the
//! `publishDiagnostics` it answers with, through `descent lsp` itself (spawned, JSON-RPC on its
//! stdin/stdout: the server's own handler path, framing and serialization included), and the
//! in-process check + pre-solve analysis it runs per change (`cargo bench -p descent --bench
//! lsp`). Target (issue 11): ≤ 10 ms per keystroke; numbers in docs/performance.md.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

use criterion::{criterion_group, Criterion};
use serde_json::{json, Value};

#[path = "../../dsl/benches/common/mission.rs"]
mod mission;
use mission::generated;

struct Server {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    next_id: i64,
}

impl Server {
    fn start() -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_descent"))
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start descent lsp");
        let stdin = child.stdin.take().expect("stdin");
        let stdout = BufReader::new(child.stdout.take().expect("stdout"));
        Server {
            child,
            stdin,
            stdout,
            next_id: 0,
        }
    }

    fn send(&mut self, message: Value) {
        let body = message.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).expect("write");
        self.stdin.flush().expect("flush");
    }

    fn read(&mut self) -> Value {
        let mut length = 0;
        loop {
            let mut line = String::new();
            assert!(
                self.stdout.read_line(&mut line).expect("read") > 0,
                "closed"
            );
            let line = line.trim_end();
            if line.is_empty() {
                break;
            }
            if let Some(n) = line.strip_prefix("Content-Length: ") {
                length = n.parse().expect("a length");
            }
        }
        let mut body = vec![0; length];
        self.stdout.read_exact(&mut body).expect("read");
        serde_json::from_slice(&body).expect("JSON")
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        self.send(json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        loop {
            let m = self.read();
            if m["id"] == id {
                return m;
            }
        }
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    /// The diagnostics of the next `publishDiagnostics` for `uri`.
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        loop {
            let m = self.read();
            if m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri {
                return m["params"]["diagnostics"]
                    .as_array()
                    .expect("array")
                    .clone();
            }
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn bench(c: &mut Criterion) {
    let src = generated(1001);
    assert!(src.lines().count() >= 1000, "{} lines", src.lines().count());
    // One keystroke: a digit of the first const, which every later const depends on.
    let edited = src.replacen("const c0 = 1 m", "const c0 = 2 m", 1);
    assert_ne!(edited, src);
    // Not on disk: the document lives in the editor only, as an unsaved buffer.
    let uri = "file:///descent-bench-lsp/big.descent";

    let mut group = c.benchmark_group("lsp");
    group
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));

    group.bench_function("check 1000-line mission (in process)", |b| {
        b.iter(|| compiler::check::check_source("big.descent", std::hint::black_box(&src)))
    });
    let checked = compiler::check::check_source("big.descent", &src);
    group.bench_function("analyze only (in process)", |b| {
        b.iter_batched(
            || checked.clone(),
            |mut r| compiler::check::analyze(&mut r),
            criterion::BatchSize::LargeInput,
        )
    });
    group.bench_function("check + analyze 1000-line mission (in process)", |b| {
        b.iter(|| {
            let mut r = compiler::check::check_source("big.descent", std::hint::black_box(&src));
            compiler::check::analyze(&mut r)
        })
    });

    let mut server = Server::start();
    server.request(
        "initialize",
        json!({ "processId": null, "rootUri": null, "capabilities": {} }),
    );
    server.notify("initialized", json!({}));
    server.notify(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri, "languageId": "descent", "version": 1, "text": src } }),
    );
    let first = server.diagnostics(uri);
    let errors: Vec<&Value> = first.iter().filter(|d| d["severity"] == 1).collect();
    assert!(errors.is_empty(), "{errors:#?}");
    let mut version = 1;
    group.bench_function(
        "keystroke: didChange → publishDiagnostics, 1000-line mission",
        |b| {
            b.iter(|| {
                version += 1;
                let text = if version % 2 == 0 { &edited } else { &src };
                server.notify(
                    "textDocument/didChange",
                    json!({ "textDocument": { "uri": uri, "version": version },
                        "contentChanges": [{ "text": text }] }),
                );
                server.diagnostics(uri)
            })
        },
    );
    group.finish();

    // The machine is shared (load 4–9 on 2 cores), so wall times include waiting for a core:
    // the server's own CPU time per keystroke (Linux: utime + stime of /proc/PID/stat, in
    // USER_HZ = 100 ticks per second) says what a keystroke costs on a free core.
    if let Some(before) = cpu_ticks(server.child.id()) {
        let n = 300;
        for _ in 0..n {
            version += 1;
            let text = if version % 2 == 0 { &edited } else { &src };
            server.notify(
                "textDocument/didChange",
                json!({ "textDocument": { "uri": uri, "version": version },
                        "contentChanges": [{ "text": text }] }),
            );
            server.diagnostics(uri);
        }
        if let Some(after) = cpu_ticks(server.child.id()) {
            let ms = (after - before) as f64 * 10.0 / n as f64;
            println!("lsp/keystroke: server CPU time {ms:.2} ms per keystroke ({n} keystrokes)");
        }
    }
    let r = server.request("shutdown", Value::Null);
    assert_eq!(r["result"], Value::Null);
    server.notify("exit", Value::Null);
}

/// utime + stime of a process, in clock ticks (`None` off Linux).
fn cpu_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the `(comm)`, which may hold spaces: state is field 3, utime 14, stime 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split(' ').collect();
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some(utime + stime)
}

criterion_group!(benches, bench);

/// `LSP_ONCE=N` runs the per-change work in process (check + analyze) N times and exits without
/// criterion or the server, for instruction counts that do not depend on the machine's load:
/// `LSP_ONCE=10 valgrind --tool=callgrind target/release/deps/lsp-…`; `LSP_DUMP=path` also
/// writes the generated mission there (to drive `valgrind … descent lsp` with it).
fn main() {
    if let Some(n) = std::env::var("LSP_ONCE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let src = generated(1001);
        if let Ok(out) = std::env::var("LSP_DUMP") {
            std::fs::write(out, &src).expect("dump");
        }
        for _ in 0..n {
            let mut r = compiler::check::check_source("big.descent", std::hint::black_box(&src));
            std::hint::black_box(compiler::check::analyze(&mut r));
        }
        println!("{n} checks of {} lines", src.lines().count());
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
