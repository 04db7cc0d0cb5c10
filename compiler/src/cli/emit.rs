//! `descent emit FILE [--mission NAME] --out DIR [--name CRATE] [--bench] [--c-api]`: a standalone Rust solver
//! crate. The file is checked and the mission selected (their diagnostics, nothing written),
//! the output directory vetted ([`vet_out`]: a non-empty directory is refused unless it holds a
//! previous emit of the same mission), and the crate that `compiler::emit::emit` gives is
//! written ([`write_crate`]), its Rust files through `rustfmt` when it is installed. A mission
//! `compiler::emit::emit` refuses (E0701) writes nothing.

use std::path::{Path, PathBuf};

use compiler::emit::{emit, marker, Crate, EmitOptions, MARKER};

use super::{check_or_report, input_error, print_diagnostics, print_error, select_mission};
use super::{EXIT_INPUT, EXIT_OK, EXIT_SOLVER};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mission file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Which mission of the file (may be left out when the file holds one).
    #[arg(long, value_name = "NAME")]
    pub mission: Option<String>,
    /// Directory to write the crate into (Cargo.toml, src/lib.rs, README.md, tests/).
    #[arg(long, value_name = "DIR", required = true)]
    pub out: PathBuf,
    /// The crate's name (default: the mission's, as `fig7-solver`).
    #[arg(long, value_name = "CRATE")]
    pub name: Option<String>,
    /// Also write `benches/resolve.rs`: criterion benches of the re-solve against a bare
    /// Clarabel solve (a successive crate: each SCvx iteration against its subproblem's bare
    /// solve); adds criterion as a dev-dependency.
    #[arg(long)]
    pub bench: bool,
    /// Also write a C ABI: `include/<crate>.h`, `src/c_api.rs` (`extern "C"` functions),
    /// `c/example.c`, and a static and a shared library among the crate's outputs.
    #[arg(long)]
    pub c_api: bool,
}

pub fn run(args: Args) -> u8 {
    let mut result = match check_or_report(&args.file, false) {
        Ok(r) => r,
        Err(code) => return code,
    };
    let Some(program) = result.program.as_ref() else {
        return input_error(&result.sources, &result.diagnostics, false, None);
    };
    let mission = match select_mission(
        program,
        args.mission.as_deref(),
        &args.file,
        &mut result.sources,
    ) {
        Ok(i) => &program.missions[i],
        Err(d) => return input_error(&result.sources, &[d], false, None),
    };
    let file_name = args
        .file
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let mark = marker(&file_name, &mission.name);
    if let Err(why) = vet_out(&args.out, &mark) {
        print_error(why);
        return EXIT_INPUT;
    }
    let options = EmitOptions {
        crate_name: args.name.clone(),
        bench: args.bench,
        c_api: args.c_api,
        ..EmitOptions::default()
    };
    let krate = match emit(mission, &result.sources, &options) {
        Ok(c) => formatted(c),
        Err(d) => {
            print_diagnostics(&result.sources, &[d]);
            return EXIT_SOLVER;
        }
    };
    match write_crate(&args.out, &krate, &mark) {
        Ok(()) => EXIT_OK,
        Err(e) => {
            print_error(format!("cannot write `{}`: {e}", args.out.display()));
            EXIT_SOLVER
        }
    }
}

/// The crate with its Rust files through `rustfmt` when it is installed (the generator writes
/// them nearly formatted; a file rustfmt cannot take is kept as generated).
fn formatted(mut krate: Crate) -> Crate {
    for f in &mut krate.files {
        if f.path.extension().is_some_and(|e| e == "rs") {
            if let Some(text) = rustfmt(&f.text) {
                f.text = text;
            }
        }
    }
    krate
}

fn rustfmt(text: &str) -> Option<String> {
    use std::io::Write as _;
    use std::process::{Command, Stdio};
    let mut child = Command::new(std::env::var_os("RUSTFMT").unwrap_or_else(|| "rustfmt".into()))
        .args(["--edition", "2021", "--emit", "stdout", "--quiet"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let mut stdin = child.stdin.take()?;
    let input = text.to_string();
    // Written from a thread so that a large file cannot block on a full stdout pipe.
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().ok()?;
    writer.join().ok()?.ok()?;
    (out.status.success() && !out.stdout.is_empty())
        .then(|| String::from_utf8(out.stdout).ok())
        .flatten()
}

/// May the crate be written to `out`? Yes when it does not exist, is an empty directory, or
/// holds a previous emit of the same mission (its [`MARKER`] file reads `mark`).
pub fn vet_out(out: &Path, mark: &str) -> Result<(), String> {
    let shown = out.display();
    let entries = match std::fs::read_dir(out) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(_) if out.exists() && !out.is_dir() => {
            return Err(format!("`{shown}` exists and is not a directory"))
        }
        Err(e) => return Err(format!("cannot read `{shown}`: {e}")),
    };
    if entries.count() == 0 {
        return Ok(());
    }
    match std::fs::read_to_string(out.join(MARKER)) {
        Ok(m) if m == mark => Ok(()),
        Ok(_) => Err(format!(
            "`{shown}` holds the emit of another mission (see its {MARKER}); choose another --out"
        )),
        Err(_) => Err(format!(
            "`{shown}` is not empty and holds no previous emit ({MARKER}); choose another --out"
        )),
    }
}

/// Writes the crate's files under `out` (created if needed) and the marker last, so that a
/// directory with a marker holds a whole emit. Files of an earlier emit that this one does
/// not write are left alone.
pub fn write_crate(out: &Path, krate: &Crate, mark: &str) -> std::io::Result<()> {
    std::fs::create_dir_all(out)?;
    for f in &krate.files {
        let path = out.join(&f.path);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, &f.text)?;
    }
    std::fs::write(out.join(MARKER), mark)
}

#[cfg(test)]
mod tests {
    use super::*;
    use compiler::emit::File;

    fn temp(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("descent-cli-emit-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn an_output_directory_is_written_fresh_or_over_the_same_missions_emit_only() {
        let dir = temp("vet");
        let fig7 = marker("quickstart.descent", "Fig7");
        assert_eq!(vet_out(&dir, &fig7), Ok(()), "a missing directory");
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(vet_out(&dir, &fig7), Ok(()), "an empty directory");
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        assert!(vet_out(&dir, &fig7)
            .unwrap_err()
            .contains("holds no previous emit"));
        std::fs::remove_file(dir.join("notes.txt")).unwrap();

        let krate = Crate {
            name: "fig7-solver".into(),
            files: vec![File {
                path: "src/lib.rs".into(),
                text: "//! one\n".into(),
            }],
        };
        write_crate(&dir, &krate, &fig7).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join(MARKER)).unwrap(), fig7);
        assert_eq!(vet_out(&dir, &fig7), Ok(()), "the same mission's emit");
        let other = marker("quickstart.descent", "Fig5");
        assert!(vet_out(&dir, &other)
            .unwrap_err()
            .contains("another mission"));
        let again = Crate {
            files: vec![File {
                path: "src/lib.rs".into(),
                text: "//! two\n".into(),
            }],
            ..krate
        };
        write_crate(&dir, &again, &fig7).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("src/lib.rs")).unwrap(),
            "//! two\n"
        );

        let file = dir.join("src/lib.rs");
        assert!(vet_out(&file, &fig7)
            .unwrap_err()
            .contains("not a directory"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
