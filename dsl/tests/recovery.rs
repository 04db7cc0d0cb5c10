//! The recovering parse (`parse_recovering`): several errors of one file, each with its span;
//! a broken item leaves the rest of the file read; on a valid file it is `parse` exactly; and
//! whatever the input, `parse`'s diagnostic is among its diagnostics (worded the same) and it
//! never panics.

use dsl::ast::*;
use dsl::{parse, parse_recovering, strip_spans, Diagnostic, FileId};
use proptest::prelude::*;

const F: FileId = FileId(2);

fn collect(dir: &std::path::Path, out: &mut Vec<(String, String)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if !p.ends_with("target") && !p.ends_with(".git") {
                collect(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "descent") {
            if let Ok(s) = std::fs::read_to_string(&p) {
                out.push((p.display().to_string(), s));
            }
        }
    }
}

/// Every `.descent` file of the workspace, with its path.
fn corpus() -> Vec<(String, String)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut out = Vec::new();
    collect(&root, &mut out);
    out.sort();
    out
}

/// The workspace files that parse (read once).
fn valid_files() -> &'static [String] {
    static FILES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    FILES.get_or_init(|| {
        corpus()
            .into_iter()
            .map(|(_, s)| s)
            .filter(|s| s.len() < 20_000 && parse(F, s).is_ok())
            .collect()
    })
}

/// `(code, text under the primary span)` of each diagnostic.
fn found<'a>(src: &'a str, ds: &[Diagnostic]) -> Vec<(&'static str, &'a str)> {
    ds.iter()
        .map(|d| (d.code, &src[d.primary.span.range()]))
        .collect()
}

fn stripped(mut f: File) -> File {
    strip_spans(&mut f);
    f.comments.clear();
    f
}

fn broken(it: &Item) -> &BrokenItem {
    match &it.kind {
        ItemKind::Error(b) => b,
        k => panic!("not broken: {k:?}"),
    }
}

#[test]
fn several_errors_each_with_its_span() {
    let src = "\
model M {
    state r: vec3[m]
    state v vec3[m/s]
    der r = v
}

vehicle Lander {
    wet_mass = 1905 kg
    dry_mass = 1505 kgs
}

const k = 1e

mission A {
    minimize fuel
    subject to { norm(T) <= }
    horizon { step = 1 s  time = 60 s }
}

/// nothing after this
";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(
        found(src, &ds),
        [
            ("E0101", "vec3"),
            ("E0103", "kgs"),
            ("E0104", "1e"),
            ("E0101", "}"),
            ("E0109", "/// nothing after this"),
        ],
        "{ds:#?}"
    );
    // The first is exactly what `parse` reports.
    assert_eq!(Some(&ds[0]), parse(F, src).err().as_ref());
    let names: Vec<(&str, Option<&str>)> = file
        .items
        .iter()
        .map(|it| {
            (
                it.kind.keyword().as_str(),
                it.kind.name().map(|n| n.name.as_str()),
            )
        })
        .collect();
    assert_eq!(
        names,
        [
            ("model", Some("M")),
            ("vehicle", Some("Lander")),
            ("const", Some("k")),
            ("mission", Some("A"))
        ]
    );
    // Statements before and after each error are kept.
    let Some(ItemKind::Model { stmts, .. }) = broken(&file.items[0]).partial.as_deref() else {
        panic!("{:?}", file.items[0])
    };
    let kinds: Vec<String> = stmts.iter().map(|s| format!("{:?}", s.kind)).collect();
    assert_eq!(stmts.len(), 2, "{kinds:#?}");
    assert!(matches!(&stmts[0].kind, ModelStmtKind::State { name, .. } if name.name == "r"));
    assert!(matches!(&stmts[1].kind, ModelStmtKind::Der { state, .. } if state.name == "r"));
    let Some(ItemKind::Record { fields, .. }) = broken(&file.items[1]).partial.as_deref() else {
        panic!("{:?}", file.items[1])
    };
    assert_eq!(fields.len(), 1);
    assert_eq!(fields[0].name.name, "wet_mass");
    assert!(broken(&file.items[2]).partial.is_none());
    let Some(ItemKind::Mission { stmts, .. }) = broken(&file.items[3]).partial.as_deref() else {
        panic!("{:?}", file.items[3])
    };
    assert!(matches!(stmts[0].kind, MissionStmtKind::Objective { .. }));
    assert!(
        matches!(&stmts[1].kind, MissionStmtKind::SubjectTo { constraints } if constraints.is_empty())
    );
    assert!(matches!(stmts[2].kind, MissionStmtKind::Horizon { .. }));
    assert_eq!(stmts.len(), 3);
    // Each broken item's span: from its keyword to its last token.
    assert_eq!(
        &src[file.items[1].span.range()],
        "vehicle Lander {\n    wet_mass = 1905 kg\n    dry_mass = 1505 kgs\n}"
    );
    assert_eq!(&src[broken(&file.items[1]).keyword_span.range()], "vehicle");
}

#[test]
fn a_missing_brace_leaves_the_later_items_read() {
    let mission = "\
/// The mission.
mission M {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = Lander.alpha)
    minimize fuel
    horizon { step = 1 s  time = 60 s }
}
";
    let src = format!(
        "/// The lander.\nvehicle Lander {{\n    wet_mass = 1905 kg\n    dry_mass = 1505 kg\n\n{mission}\nconst g = 9.807 m/s^2\n"
    );
    let (file, ds) = parse_recovering(F, &src);
    assert_eq!(found(&src, &ds), [("E0106", "mission")], "{ds:#?}");
    assert_eq!(file.items.len(), 3);
    let b = broken(&file.items[0]);
    assert_eq!(b.keyword, ItemKeyword::Vehicle);
    assert_eq!(b.name.as_ref().map(|n| n.name.as_str()), Some("Lander"));
    assert_eq!(file.items[0].doc.as_deref(), Some("The lander."));
    let Some(ItemKind::Record { fields, .. }) = b.partial.as_deref() else {
        panic!("{b:?}")
    };
    let names: Vec<&str> = fields.iter().map(|f| f.name.name.as_str()).collect();
    assert_eq!(names, ["wet_mass", "dry_mass"]);
    // The mission and the const are what they are on their own (doc comment included).
    let alone = stripped(parse(F, mission).unwrap());
    let mut rest = stripped(file.clone());
    rest.items.remove(0);
    assert_eq!(rest.items[0], alone.items[0]);
    assert!(matches!(rest.items[1].kind, ItemKind::Const { .. }));
}

#[test]
fn an_unclosed_block_inside_an_item_keeps_the_statements_after_it() {
    // An unclosed `subject to {`: the `horizon` line, indented as the statements of the
    // mission, is read as one of them.
    let src = "\
mission A {
    minimize fuel
    subject to {
        norm(v) <= 90 m/s

    horizon { step = 1 s }
    convexify lossless
}
model point_mass {
    state r: vec3[m]
    der r = [0, 0, 0] m/s
}
";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(found(src, &ds), [("E0106", "horizon")]);
    let Some(ItemKind::Mission { stmts, .. }) = broken(&file.items[0]).partial.as_deref() else {
        panic!()
    };
    let kinds: Vec<&str> = stmts
        .iter()
        .map(|s| match s.kind {
            MissionStmtKind::Objective { .. } => "objective",
            MissionStmtKind::SubjectTo { .. } => "subject to",
            MissionStmtKind::Horizon { .. } => "horizon",
            MissionStmtKind::Convexify { .. } => "convexify",
            _ => "other",
        })
        .collect();
    assert_eq!(kinds, ["objective", "subject to", "horizon", "convexify"]);
    // The constraint before the missing `}` is kept.
    let MissionStmtKind::SubjectTo { constraints } = &stmts[1].kind else {
        panic!()
    };
    assert_eq!(constraints.len(), 1);
    assert_eq!(
        &src[stmts[1].span.range()],
        "subject to {\n        norm(v) <= 90 m/s"
    );
    assert!(matches!(file.items[1].kind, ItemKind::Model { .. }));
}

#[test]
fn a_subject_to_block_is_read_constraint_by_constraint() {
    let src = "\
mission A {
    minimize fuel
    subject to {
        norm(T) <= 3 N
        norm(v) <= (90 m/s
        altitude(r) >= 0 m
        during 0% .. 50% { glide_slope(r, 4 deg) }
        norm(w) <= 60 furlongs
        pointing(T, 90 deg)
        norm(v) <= 1 m/ s
    }
    horizon { step = 1 s }
}
";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(
        found(src, &ds),
        [("E0106", "altitude"), ("E0103", "furlongs"), ("E0105", "/")],
        "{ds:#?}"
    );
    assert_eq!(Some(&ds[0]), parse(F, src).err().as_ref());
    let Some(ItemKind::Mission { stmts, .. }) = broken(&file.items[0]).partial.as_deref() else {
        panic!()
    };
    let MissionStmtKind::SubjectTo { constraints } = &stmts[1].kind else {
        panic!("{:?}", stmts[1])
    };
    let kept: Vec<&str> = constraints.iter().map(|c| &src[c.span.range()]).collect();
    assert_eq!(
        kept,
        [
            "norm(T) <= 3 N",
            "altitude(r) >= 0 m",
            "during 0% .. 50% { glide_slope(r, 4 deg) }",
            "pointing(T, 90 deg)"
        ]
    );
    assert!(matches!(stmts[2].kind, MissionStmtKind::Horizon { .. }));
}

#[test]
fn an_error_in_a_nested_block_resumes_at_the_items_level() {
    // After the bad unit inside `control pid { … }`, `kp = …` (deeper) is not taken for a
    // setting of the simulation; `errors { … }` is read.
    let src = "\
simulation S {
    mission Fig7
    control pid {
        rate = 20 Hertz
        kp = 0.875
    }
    errors { a ~ normal(0, 1) per step }
}
table T(h: m) -> scalar {
    0 m => 1
    1 m => 2 + 
    2 m => 3
}
table U(h: m) -> scalar {
    -10 m => 1
    -5 m => 2
    0 m => 3
}
";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(
        found(src, &ds),
        [("E0103", "Hertz"), ("E0101", ">"), ("E0101", ">")],
        "{ds:#?}"
    );
    // Only the negative key gets the help about `;`.
    assert!(ds[1].help.is_none(), "{:?}", ds[1].help);
    assert!(ds[2].help.as_deref().is_some_and(|h| h.contains(';')));
    let Some(ItemKind::Simulation { stmts, .. }) = broken(&file.items[0]).partial.as_deref() else {
        panic!()
    };
    assert!(matches!(stmts[0].kind, SimulationStmtKind::Mission { .. }));
    assert!(matches!(&stmts[1].kind, SimulationStmtKind::Errors { draws } if draws.len() == 1));
    assert_eq!(stmts.len(), 2);
    // The row before the error is kept, not the one that fails.
    let Some(ItemKind::Table { rows, .. }) = broken(&file.items[1]).partial.as_deref() else {
        panic!()
    };
    assert_eq!(rows.len(), 1, "{rows:?}");
    assert_eq!(file.items.len(), 3);
}

#[test]
fn text_that_starts_no_item_is_skipped_to_the_next_item() {
    let src = "const a = 1\nfoo bar baz\n/// Doc of b.\nconst b = 2 +\nconst c = 3\n";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(
        found(src, &ds),
        [("E0101", "foo"), ("E0101", "const")],
        "{ds:#?}"
    );
    // After `2 +`, pest's words for what could continue the expression.
    assert!(
        ds[1].message.starts_with("expected an expression"),
        "{}",
        ds[1].message
    );
    let names: Vec<&str> = file
        .items
        .iter()
        .map(|it| it.kind.name().map_or("?", |n| n.name.as_str()))
        .collect();
    assert_eq!(names, ["a", "b", "c"]);
    assert_eq!(file.items[1].doc.as_deref(), Some("Doc of b."));
    assert!(matches!(file.items[2].kind, ItemKind::Const { .. }));
}

#[test]
fn the_rest_of_a_line_that_starts_no_item_breaks_the_item_before_it() {
    // Pest reads `def drag(v) = 0.5` and `const a = 3`; the rest of their lines shows that they
    // are not what was written. `const b = 1` ends its line: it stands.
    let src = "def drag(v) = 0.5 * * norm(v)\nconst a = 3 4\nconst b = 1\n) x\nconst c = 2\n";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(
        found(src, &ds),
        [("E0101", "*"), ("E0101", "4"), ("E0101", ")")]
    );
    let kinds: Vec<(&str, bool)> = file
        .items
        .iter()
        .map(|it| {
            (
                it.kind.name().map_or("?", |n| n.name.as_str()),
                matches!(it.kind, ItemKind::Error(_)),
            )
        })
        .collect();
    assert_eq!(
        kinds,
        [("drag", true), ("a", true), ("b", false), ("c", false)]
    );
    assert_eq!(
        &src[file.items[0].span.range()],
        "def drag(v) = 0.5 * * norm(v)"
    );
}

#[test]
fn an_unterminated_import_keeps_the_path_meant() {
    let src = "import \"lib/mars.descent   // Mars\nconst a = 1\n";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(found(src, &ds), [("E0102", "\"lib/mars.descent   // Mars")]);
    let b = broken(&file.items[0]);
    assert!(
        matches!(b.partial.as_deref(), Some(ItemKind::Import { path, .. }) if path == "lib/mars.descent"),
        "{b:?}"
    );
    assert!(matches!(file.items[1].kind, ItemKind::Const { .. }));
}

#[test]
fn a_broken_header_still_names_the_item_when_it_got_that_far() {
    let src =
        "model M ( state r: vec3 }\nvehicle { a = 1 }\ntable T(h: m -> scalar { 0 => 1 1 => 2 }\n";
    let (file, ds) = parse_recovering(F, src);
    assert_eq!(ds.len(), 3, "{ds:#?}");
    let heads: Vec<(&str, Option<&str>, bool)> = file
        .items
        .iter()
        .map(|it| {
            let b = broken(it);
            (
                b.keyword.as_str(),
                b.name.as_ref().map(|n| n.name.as_str()),
                b.partial.is_some(),
            )
        })
        .collect();
    assert_eq!(
        heads,
        [
            ("model", Some("M"), false),
            ("vehicle", None, false),
            ("table", Some("T"), false)
        ]
    );
}

#[test]
fn every_workspace_file_reads_as_parse_reads_it() {
    let mut n = 0;
    for (path, src) in corpus() {
        let (file, ds) = parse_recovering(F, &src);
        match parse(F, &src) {
            Ok(f) => {
                assert_eq!(file, f, "{path}");
                assert!(ds.is_empty(), "{path}: {ds:?}");
                n += 1;
            }
            Err(d) => {
                assert!(ds.contains(&d), "{path}: {d:?} not in {ds:#?}");
                // The UI inputs mark each error they want; recovery may find no others there.
                let sorted = ds
                    .windows(2)
                    .all(|w| w[0].primary.span.start <= w[1].primary.span.start);
                assert!(sorted, "{path}: {ds:#?}");
            }
        }
    }
    assert!(n > 60, "{n}");
}

#[test]
fn odd_forms_read_as_parse_reads_them() {
    // Valid forms the fast path leaves to pest (src/fast.rs), and errors next to them.
    for src in [
        "const a = f (1)\nconst b = 2",
        "mission M { final { v = e[0, 0, 0] m/s } }",
        "mission M { final { v = e[0, 0, 0] m/s } minimize\n}",
        "vehicle V { a = f (1)  b = 2 }",
        "vehicle V { a = f (1)  b = }",
        "model m { let a = x (1) der r = a }\nconst c = 1",
        "\u{FEFF}const a = 1",
        "const a = 1\u{FEFF}\nconst b = 2",
        "const a = 1\u{FEFF}\nconst b = ",
        "table T(x: 1) -> scalar { 0 => f (1)  1 => 2 }",
        "table T(x: 1) -> scalar { 0 => f (1) }",
        "simulation S { record { a = f (1) } step = 1 s }",
        "/// doc\n/// more\nvehicle V { /// a\n a = f (1) }\n/// orphan",
    ] {
        let (file, ds) = parse_recovering(F, src);
        match parse(F, src) {
            Ok(f) => {
                assert_eq!(file, f, "{src}");
                assert!(ds.is_empty(), "{src}: {ds:?}");
            }
            Err(d) => assert!(ds.contains(&d), "{src}: {d:?} not in {ds:#?}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Properties

const PIECES: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ";",
    "=",
    "..",
    ".",
    "-",
    "^",
    "*",
    "/",
    " ",
    "\n",
    "//",
    "///",
    "\"",
    "m",
    "s^2",
    "1",
    "1e",
    "0.5",
    "%",
    "in",
    "and",
    "during",
    "mission",
    "x",
    " m ",
    "é",
    "\t",
    "=>",
    "~",
    "per",
    "\nconst",
    "\nmodel M {",
    "}\n",
];

fn apply(src: &str, edits: &[(bool, usize, usize)]) -> String {
    let mut s = src.to_string();
    for &(delete, at, n) in edits {
        let len = s.len().max(1);
        let mut a = at % len;
        while a > 0 && !s.is_char_boundary(a) {
            a -= 1;
        }
        if delete {
            let mut b = (a + n % 12).min(s.len());
            while b < s.len() && !s.is_char_boundary(b) {
                b += 1;
            }
            s.replace_range(a..b, "");
        } else {
            s.insert_str(a, PIECES[n % PIECES.len()]);
        }
    }
    s
}

/// Items that are broken in some way, each on its own lines.
const BROKEN: &[&str] = &[
    "vehicle Broken {\n    a = 1 +\n",
    "vehicle Broken {\n    a = 1\n",
    "mission X {\n    subject to {\n        norm(T) <= 3 N\n",
    "mission X {\n    minimize\n}\n",
    "const = 3\n",
    "const c = f(1,\n",
    "model M { state r vec3 }\n",
    "model M {\n    state r: vec3[m]\n    der r =\n",
    "foo bar\n",
    "table T(h: m) -> scalar { 0 m => 1 }\n",
    "table T(h: m) -> scalar {\n    0 m => 1\n",
    "simulation S {\n    control pid { kp = }\n",
    "campaign C { disperse { x ~ } }\n",
    "sweep W { vary by }\n",
    "sweep W { vary r0, by [5 %] }\n",
    "def f(a, = a\n",
    "import \"lib\n",
    "/// orphan\n}\n",
    "mission X {\n",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    /// On any input: no panic; `parse`'s diagnostic is among the recovered ones (and a valid
    /// file gives `parse`'s tree and nothing else); the diagnostics are in order, E01xx, with
    /// spans inside the file on character boundaries; item spans inside the file.
    #[test]
    fn edited_files_recover(
        which in any::<usize>(),
        edits in prop::collection::vec((any::<bool>(), any::<usize>(), any::<usize>()), 1..5),
    ) {
        let fx = valid_files();
        let src = apply(&fx[which % fx.len()], &edits);
        let (file, ds) = parse_recovering(F, &src);
        match parse(F, &src) {
            Ok(f) => {
                prop_assert_eq!(&file, &f);
                prop_assert!(ds.is_empty());
            }
            Err(d) => prop_assert!(ds.contains(&d), "{:?} not in {:#?}\n{}", d, ds, src),
        }
        let mut last = 0;
        for d in &ds {
            let s = d.primary.span;
            prop_assert!(d.code.starts_with("E01"), "{}", d.code);
            prop_assert!(s.start <= s.end && s.end as usize <= src.len());
            prop_assert!(src.is_char_boundary(s.start as usize) && src.is_char_boundary(s.end as usize));
            prop_assert!(s.start >= last, "out of order: {:#?}", ds);
            last = s.start;
        }
        for it in &file.items {
            prop_assert!(it.span.start <= it.span.end && it.span.end as usize <= src.len());
        }
    }

    /// A valid file, a broken item, a valid file: the items of both valid files are read as
    /// they are on their own.
    #[test]
    fn a_broken_item_leaves_the_rest_of_the_file_read(
        a in any::<usize>(),
        b in any::<usize>(),
        which in 0usize..BROKEN.len(),
    ) {
        let fx = valid_files();
        let (first, second) = (&fx[a % fx.len()], &fx[b % fx.len()]);
        let src = format!("{first}\n{}\n{second}", BROKEN[which]);
        let (file, ds) = parse_recovering(F, &src);
        prop_assert!(!ds.is_empty(), "no error in\n{}", src);
        let file = stripped(file);
        let head = stripped(parse(F, first).unwrap()).items;
        let tail = stripped(parse(F, second).unwrap()).items;
        prop_assert!(file.items.len() >= head.len() + tail.len(), "{:#?}", file.items);
        prop_assert_eq!(&file.items[..head.len()], &head[..]);
        prop_assert_eq!(&file.items[file.items.len() - tail.len()..], &tail[..], "{}", src);
    }
}

/// Layout between tokens (kept valid).
const LAYOUT: &[&str] = &[
    " // c\n",
    "\n// own\n",
    "\n\n",
    "\n/// doc\n",
    "\t",
    " ;",
    "\r\n",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    /// On a valid file the recovering parse is `parse`.
    #[test]
    fn valid_files_read_as_parse_reads_them(
        which in any::<usize>(),
        places in prop::collection::vec((any::<usize>(), 0usize..LAYOUT.len()), 0..5),
    ) {
        let fx = valid_files();
        let mut src = fx[which % fx.len()].clone();
        for (at, piece) in places {
            let gaps: Vec<usize> = src
                .char_indices()
                .filter(|&(i, c)| c == '\n' && !src[src[..i].rfind('\n').map_or(0, |p| p + 1)..i].contains("//"))
                .map(|(i, _)| i)
                .collect();
            if gaps.is_empty() {
                break;
            }
            src.insert_str(gaps[at % gaps.len()], LAYOUT[piece]);
        }
        let (file, ds) = parse_recovering(F, &src);
        match parse(F, &src) {
            Ok(f) => {
                prop_assert_eq!(file, f);
                prop_assert!(ds.is_empty());
            }
            Err(d) => prop_assert!(ds.contains(&d)),
        }
    }
}
