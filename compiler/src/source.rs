//! Source files and how they are loaded.
//!
//! Architecture invariant: the compiler does no I/O. The CLI passes a [`FileLoader`] that reads
//! the disk; tests and the language server pass in-memory ones. [`FileId`]`(0)` is always the
//! built-in prelude.

use std::path::{Path, PathBuf};

use dsl::FileId;

#[derive(Debug, Clone)]
pub struct SourceFile {
    /// The name diagnostics show: the path as given on the command line or in `import`,
    /// or `<prelude>`.
    pub name: String,
    /// The normalized path used for import resolution and cycle detection.
    pub path: PathBuf,
    pub text: String,
}

/// All files read during one check, indexed by [`FileId`].
#[derive(Debug, Clone, Default)]
pub struct SourceMap {
    pub files: Vec<SourceFile>,
}

impl SourceMap {
    pub fn add(&mut self, name: impl Into<String>, path: PathBuf, text: String) -> FileId {
        self.files.push(SourceFile {
            name: name.into(),
            path,
            text,
        });
        FileId((self.files.len() - 1) as u32)
    }

    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }
}

/// Largest source file read (4 MiB; the literature missions are a few kB): a bigger file is
/// refused before it is read ([`LoadError::TooLarge`]).
pub const MAX_SOURCE_BYTES: u64 = 4 << 20;

/// Why a source file could not be loaded.
#[derive(Debug)]
pub enum LoadError {
    /// The file system said no (not found, no permission, …).
    Io(std::io::Error),
    /// A directory, a FIFO, a device (`/dev/zero`): only regular files are read.
    NotAFile,
    /// Larger than [`MAX_SOURCE_BYTES`].
    TooLarge { size: u64 },
    /// Not UTF-8: `text` is the file with each invalid sequence replaced by U+FFFD (the bytes
    /// before `valid_up_to` are unchanged, so a span there means the same in both), `byte`
    /// the first invalid byte.
    NotUtf8 {
        text: String,
        valid_up_to: usize,
        byte: u8,
    },
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Io(e) => write!(f, "{e}"),
            LoadError::NotAFile => write!(f, "not a regular file"),
            LoadError::TooLarge { size } => write!(
                f,
                "{size} bytes; a source file may hold at most {MAX_SOURCE_BYTES} bytes (4 MiB)"
            ),
            LoadError::NotUtf8 {
                valid_up_to, byte, ..
            } => write!(
                f,
                "not UTF-8 text (byte 0x{byte:02X} at offset {valid_up_to})"
            ),
        }
    }
}

impl std::error::Error for LoadError {}

impl From<std::io::Error> for LoadError {
    fn from(e: std::io::Error) -> LoadError {
        LoadError::Io(e)
    }
}

/// Reads the text of a file for `import` and for the root file.
pub trait FileLoader {
    fn load(&self, path: &Path) -> Result<String, LoadError>;

    /// The identity of the file at `path` (already normalized lexically): two paths that name
    /// one file give one identity, so that it is read once and a cycle through it is seen.
    /// `None` when there is no such file.
    fn canonical(&self, path: &Path) -> Option<PathBuf>;
}

/// Reads from the file system: regular files of at most [`MAX_SOURCE_BYTES`], identified by
/// their canonical path (symlinks and `..` resolved).
pub struct DiskLoader;

impl FileLoader for DiskLoader {
    fn load(&self, path: &Path) -> Result<String, LoadError> {
        use std::io::Read;
        // Looked at before opening: opening a FIFO would block until a writer comes.
        let meta = std::fs::metadata(path)?;
        if !meta.is_file() {
            return Err(LoadError::NotAFile);
        }
        if meta.len() > MAX_SOURCE_BYTES {
            return Err(LoadError::TooLarge { size: meta.len() });
        }
        let file = std::fs::File::open(path)?;
        if !file.metadata()?.is_file() {
            return Err(LoadError::NotAFile);
        }
        let mut bytes = Vec::with_capacity(meta.len() as usize);
        file.take(MAX_SOURCE_BYTES + 1).read_to_end(&mut bytes)?;
        if bytes.len() as u64 > MAX_SOURCE_BYTES {
            // It grew while being read.
            return Err(LoadError::TooLarge {
                size: bytes.len() as u64,
            });
        }
        text_of(bytes)
    }

    fn canonical(&self, path: &Path) -> Option<PathBuf> {
        std::fs::canonicalize(path).ok()
    }
}

/// `bytes` as UTF-8 text, or [`LoadError::NotUtf8`] pointing at the first invalid byte.
pub fn text_of(bytes: Vec<u8>) -> Result<String, LoadError> {
    String::from_utf8(bytes).map_err(|e| {
        let valid_up_to = e.utf8_error().valid_up_to();
        let bytes = e.into_bytes();
        LoadError::NotUtf8 {
            text: String::from_utf8_lossy(&bytes).into_owned(),
            valid_up_to,
            byte: bytes.get(valid_up_to).copied().unwrap_or(0),
        }
    })
}

/// In-memory files by path: for tests and the language server (unsaved buffers).
#[derive(Debug, Clone, Default)]
pub struct MemoryLoader {
    pub files: Vec<(PathBuf, String)>,
}

impl MemoryLoader {
    pub fn with(mut self, path: impl Into<PathBuf>, text: impl Into<String>) -> MemoryLoader {
        self.files.push((path.into(), text.into()));
        self
    }
}

impl FileLoader for MemoryLoader {
    fn load(&self, path: &Path) -> Result<String, LoadError> {
        self.files
            .iter()
            .find(|(p, _)| p == path)
            .map(|(_, text)| text.clone())
            .ok_or_else(|| {
                LoadError::Io(std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no such file",
                ))
            })
    }

    /// Paths are identities as given (there are no links in memory).
    fn canonical(&self, path: &Path) -> Option<PathBuf> {
        self.files
            .iter()
            .any(|(p, _)| p == path)
            .then(|| path.to_path_buf())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_points_at_the_first_bad_byte() {
        let Err(LoadError::NotUtf8 {
            text,
            valid_up_to,
            byte,
        }) = text_of(b"const a = 1\nconst \xff\xfe = 2\n".to_vec())
        else {
            panic!("not UTF-8");
        };
        assert_eq!((valid_up_to, byte), (18, 0xFF));
        assert_eq!(&text[..18], "const a = 1\nconst ");
        assert!(text[18..].starts_with('\u{FFFD}'));
    }

    #[test]
    fn the_disk_loader_reads_only_regular_files_of_bounded_size() {
        let dir = std::env::temp_dir().join(format!("descent-loader-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert!(matches!(DiskLoader.load(&dir), Err(LoadError::NotAFile)));
        assert!(matches!(
            DiskLoader.load(Path::new("/dev/zero")),
            Err(LoadError::NotAFile)
        ));
        let big = dir.join("big.descent");
        std::fs::write(&big, vec![b' '; MAX_SOURCE_BYTES as usize + 1]).unwrap();
        assert!(matches!(
            DiskLoader.load(&big),
            Err(LoadError::TooLarge { .. })
        ));
        let ok = dir.join("ok.descent");
        std::fs::write(&ok, "const a = 1\n").unwrap();
        assert_eq!(DiskLoader.load(&ok).unwrap(), "const a = 1\n");
        // Two spellings of one file have one identity.
        let other = dir.join(".").join("ok.descent");
        assert_eq!(DiskLoader.canonical(&other), DiskLoader.canonical(&ok));
        assert_eq!(DiskLoader.canonical(&dir.join("missing.descent")), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
