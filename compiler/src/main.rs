//! `descent`: the command-line front end (check, fmt, explain, prelude, solve, emit, lsp).
//!
//! Exit codes (DESIGN.md, stable): 0 success; 1 input error (diagnostics, unreadable file, bad
//! command line, output that cannot be written); 2 infeasible; 3 solver failure or a stage that
//! is not available yet.

// Library code reports bad input as diagnostics and errors, never by panicking (STYLE.md);
// tests may unwrap. CI (`.ci/run`) runs clippy with `-D warnings`.
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod cli;
mod lsp;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    quiet_print_failures();
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(e) => {
            let code = if e.use_stderr() { cli::EXIT_INPUT } else { 0 };
            // `solve --json` promises one JSON object on stdout on every path.
            let json = e.use_stderr()
                && std::env::args().nth(1).as_deref() == Some("solve")
                && std::env::args().any(|a| a == "--json");
            if json {
                let message = e.kind().as_str().unwrap_or("bad command line");
                let object = serde_json::json!({
                    "status": "input_error",
                    "diagnostics": [],
                    "message": format!("bad command line: {message}"),
                });
                let _ = writeln!(std::io::stdout(), "{object}");
            }
            // Printing help to a closed pipe is not worth a panic.
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    ExitCode::from(cli::run(args))
}

/// Our own output never uses `print!` (a closed or full stdout is an error, not a panic: see
/// `cli::write_stdout`); this catches the `print!` of a dependency (Clarabel's `verbose` log):
/// a closed pipe ends the process quietly, another write error with one line on stderr, exit 1
/// either way instead of a panic's 101.
fn quiet_print_failures() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to std") {
            if !message.contains("Broken pipe") {
                let _ = writeln!(
                    std::io::stderr(),
                    "error: cannot write the output: {message}"
                );
            }
            std::process::exit(i32::from(cli::EXIT_INPUT));
        }
        default(info);
    }));
}
