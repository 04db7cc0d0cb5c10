//! The prelude shown read-only: a copy of its text written once per server to a file in the
//! temporary directory and made read-only (mode 0444), which definition and references point
//! to.
//!
//! A file, not a custom URI scheme with a content request: Neovim's built-in client and VS
//! Code open a `file:` location with no client code at all (a custom scheme needs a
//! `TextDocumentContentProvider` in VS Code and a `BufReadCmd` autocommand in Neovim), and both
//! editors see that it is not writable (Neovim sets `'readonly'` on such a buffer; VS Code
//! refuses to save it without asking). The directory's name holds the version and a hash of
//! the text, so that two servers of different versions never share a copy.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The read-only copy of the prelude, written on first use (`None` when it cannot be written:
/// then a prelude name has no location to show, as before).
pub fn path() -> Option<&'static Path> {
    static PATH: OnceLock<Option<PathBuf>> = OnceLock::new();
    PATH.get_or_init(|| match write(compiler::prelude::prelude_source()) {
        Ok(p) => Some(p),
        Err(e) => {
            super::log(&format!("cannot write the prelude's read-only copy: {e}"));
            None
        }
    })
    .as_deref()
}

/// Where the copy goes: `$TMPDIR/descent-prelude-<version>-<hash of the text>/prelude.descent`.
fn location() -> &'static Path {
    static LOCATION: OnceLock<PathBuf> = OnceLock::new();
    LOCATION.get_or_init(|| {
        let mut h = DefaultHasher::new();
        compiler::prelude::prelude_source().hash(&mut h);
        let dir = std::env::temp_dir().join(format!(
            "descent-prelude-{}-{:016x}",
            env!("CARGO_PKG_VERSION"),
            h.finish()
        ));
        compiler::check::normalize(&dir.join("prelude.descent"))
    })
}

fn write(text: &str) -> std::io::Result<PathBuf> {
    let file = location().to_path_buf();
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir)?;
    }
    if std::fs::read_to_string(&file).ok().as_deref() != Some(text) {
        if file.exists() {
            set_read_only(&file, false)?;
        }
        std::fs::write(&file, text)?;
    }
    set_read_only(&file, true)?;
    Ok(file)
}

fn set_read_only(file: &Path, read_only: bool) -> std::io::Result<()> {
    let mut permissions = std::fs::metadata(file)?.permissions();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        permissions.set_mode(if read_only { 0o444 } else { 0o644 });
    }
    #[cfg(not(unix))]
    permissions.set_readonly(read_only);
    std::fs::set_permissions(file, permissions)
}

/// Whether `path` is the prelude's copy (a document the client opened from a definition).
pub fn is_prelude(path: &Path) -> bool {
    location() == path
}
