//! The syntax UI inputs (`tests/ui/syntax/*.descent` at the workspace root) carry an inline
//! marker `//~ E01xx` on the offending line: `parse` must fail with that code (one of the codes
//! of the first marked line), its primary span on that line. (The workspace UI harness renders and snapshots the full output.)

use std::path::Path;

#[test]
fn every_syntax_ui_input_fails_on_its_marked_line() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/ui/syntax");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{dir:?}: {e}"))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "descent"))
        .collect();
    paths.sort();
    let mut codes = std::collections::BTreeSet::new();
    for path in &paths {
        let src = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        let (line, marked) = src
            .lines()
            .enumerate()
            .find_map(|(i, l)| l.find("//~ ").map(|p| (i, l[p + 4..].to_string())))
            .unwrap_or_else(|| panic!("{path:?}: no `//~ CODE` marker"));
        let d = match dsl::parse(dsl::FileId(0), &src) {
            Ok(_) => panic!("{path:?}: parses, expected {marked}"),
            Err(d) => d,
        };
        // The line may mark the checker's codes too (`//~ E0102 E0204`).
        assert!(
            marked.split_whitespace().any(|c| c == d.code),
            "{path:?}: {} {} (marked {marked})",
            d.code,
            d.message
        );
        let at = src[..d.primary.span.start as usize].matches('\n').count();
        assert_eq!(
            at,
            line,
            "{path:?}: {} reported on line {}",
            d.message,
            at + 1
        );
        codes.insert(d.code);
    }
    assert!(paths.len() >= 14, "only {} inputs", paths.len());
    let all: Vec<&str> = dsl::syntax_codes().iter().map(|c| c.code).collect();
    // The checker reports E0112 (after unit conversion): its UI input is tests/ui/tables/keys.descent.
    for c in all
        .into_iter()
        .filter(|c| !dsl::CHECKED_SYNTAX_CODES.contains(c))
    {
        assert!(codes.contains(c), "no UI input for {c}");
    }
}
