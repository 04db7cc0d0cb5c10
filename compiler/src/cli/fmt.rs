//! `descent fmt FILE… [--check]`: rewrites each file in the canonical format (idempotent).
//! With `--check` nothing is written: the unformatted files are listed on stdout and the exit
//! code is 1. A file with syntax errors is never rewritten (its errors are shown, exit 1).
//!
//! A file is replaced, never written over: the formatted text goes to a temporary file in the
//! same directory, which is then renamed onto the original (atomic on one file system), so a
//! failed write (disk full, a signal) leaves the original as it was.

use std::io::Write;
use std::path::{Path, PathBuf};

use compiler::{DiskLoader, FileLoader, SourceMap};
use dsl::FileId;

use super::{print_diagnostics, print_error, unique_paths, write_stdout, EXIT_INPUT, EXIT_OK};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Files to format in place.
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Do not write: list the files that are not formatted and exit 1 if there are any.
    #[arg(long)]
    pub check: bool,
}

/// What formatting one file found.
enum Outcome {
    Formatted,
    Changed(String),
    Failed,
}

fn format_file(path: &Path) -> Outcome {
    let text = match DiskLoader.load(path) {
        Ok(text) => text,
        Err(e) => {
            print_error(format!("cannot read `{}`: {e}", path.display()));
            return Outcome::Failed;
        }
    };
    let mut sources = SourceMap::default();
    let id = sources.add(path.display().to_string(), path.to_path_buf(), text.clone());
    debug_assert_eq!(id, FileId(0));
    match dsl::parse(id, &text) {
        Ok(ast) => {
            let formatted = dsl::format(&ast, &text);
            if formatted == text {
                Outcome::Formatted
            } else {
                Outcome::Changed(formatted)
            }
        }
        Err(diagnostic) => {
            print_diagnostics(&sources, &[diagnostic]);
            print_error(format!(
                "`{}` has syntax errors: not formatted",
                path.display()
            ));
            Outcome::Failed
        }
    }
}

/// Replaces the file at `path` by `text`: written to a new temporary file beside it (same
/// permissions), synced, then renamed over it. On any error the temporary file is removed
/// and the original is untouched. A symbolic link stays a link: the file it points to is
/// replaced.
pub fn replace_file(path: &Path, text: &str) -> std::io::Result<()> {
    let path = &std::fs::canonicalize(path)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let permissions = std::fs::metadata(path)?.permissions();
    let mut attempt = 0u32;
    let (tmp, mut file) = loop {
        let tmp = dir.join(format!(".{name}.fmt-{}-{attempt}.tmp", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                attempt += 1;
            }
            Err(e) => return Err(e),
        }
    };
    let written = file
        .write_all(text.as_bytes())
        .and_then(|()| file.sync_all())
        .and_then(|()| std::fs::set_permissions(&tmp, permissions))
        .and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

pub fn run(args: Args) -> u8 {
    let mut failed = false;
    let mut closed = false;
    for path in unique_paths(&args.files) {
        match format_file(path) {
            Outcome::Formatted => {}
            Outcome::Failed => failed = true,
            Outcome::Changed(formatted) => {
                if args.check {
                    failed = true;
                    if !closed {
                        match write_stdout(&format!("{}\n", path.display())) {
                            Ok(()) => {}
                            Err(super::Unwritten::Closed) => closed = true,
                            Err(super::Unwritten::Failed) => return EXIT_INPUT,
                        }
                    }
                } else if let Err(e) = replace_file(path, &formatted) {
                    print_error(format!("cannot write `{}`: {e}", path.display()));
                    failed = true;
                }
            }
        }
    }
    if failed {
        EXIT_INPUT
    } else {
        EXIT_OK
    }
}

#[cfg(test)]
mod tests {
    use super::replace_file;

    #[test]
    fn replacing_keeps_permissions_and_leaves_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("descent-fmt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("m.descent");
        std::fs::write(&file, "const   a = 1\n").unwrap();
        let mode = std::fs::metadata(&file).unwrap().permissions();
        replace_file(&file, "const a = 1\n").unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "const a = 1\n");
        assert_eq!(std::fs::metadata(&file).unwrap().permissions(), mode);
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "{left:?}");
        // A file that does not exist is an error, and nothing is created.
        assert!(replace_file(&dir.join("missing.descent"), "x").is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // Through a link, the target is replaced and the link stays.
        #[cfg(unix)]
        {
            let link = dir.join("link.descent");
            std::os::unix::fs::symlink(&file, &link).unwrap();
            replace_file(&link, "const b = 2\n").unwrap();
            assert!(std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink());
            assert_eq!(std::fs::read_to_string(&file).unwrap(), "const b = 2\n");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
