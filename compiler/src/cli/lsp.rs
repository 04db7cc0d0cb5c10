//! `descent lsp`: the language server on stdio (`crate::lsp`).

pub fn run() -> u8 {
    crate::lsp::run()
}
