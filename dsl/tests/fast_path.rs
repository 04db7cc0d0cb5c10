//! The hand-written fast path of `parse` (src/fast.rs) against the pest reference
//! (`parse_reference`): the same tree, spans and docs on every `.descent` file of the repository,
//! and the same result (tree or diagnostic) on randomly edited files and random token soups.

use dsl::parse::{fast_path_reads, parse_reference};
use dsl::{parse, FileId};
use proptest::prelude::*;

const F: FileId = FileId(3);

fn collect(dir: &std::path::Path, out: &mut Vec<String>) {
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
                out.push(s);
            }
        }
    }
}

/// Every `.descent` file of the workspace (missions, fixtures, UI tests, the prelude).
fn corpus() -> Vec<String> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut out = Vec::new();
    collect(&root, &mut out);
    out.sort();
    out
}

fn same(src: &str) -> Result<(), TestCaseError> {
    let fast = parse(F, src);
    let reference = parse_reference(F, src);
    prop_assert_eq!(&fast, &reference, "--- input\n{}", src);
    Ok(())
}

/// [`same`], and a valid `src` is read by the fast path alone. Only for files as people write
/// them: a few odd valid forms fall back to pest by design (see src/fast.rs).
fn same_and_fast(src: &str) -> Result<(), TestCaseError> {
    same(src)?;
    if parse_reference(F, src).is_ok() {
        prop_assert!(fast_path_reads(F, src), "fast path gave up on\n{}", src);
    }
    Ok(())
}

#[test]
fn every_workspace_file_reads_the_same() {
    let files = corpus();
    assert!(
        files.len() > 100,
        "only {} .descent files found",
        files.len()
    );
    let mut accepted = 0;
    for src in &files {
        same_and_fast(src).unwrap();
        accepted += usize::from(parse(F, src).is_ok());
    }
    assert!(accepted > 60, "{accepted} of {} parse", files.len());
}

#[test]
fn tricky_forms_read_the_same() {
    for src in [
        "const a = 1.5.x",
        "const a = x.in",
        "const a = 0..1",
        "const a = f (1)",
        "const a = f(a = 1, b == 2)",
        "const a = f(a.b = 1)",
        "const a = f(x .. y, )",
        "const a = [1, 2,] m/s^2 [0]",
        "const a = 3 m^2x",
        "const a = 3 m//c\n",
        "const a = 3 m^-1*kg/s",
        "const a = 3 m^2.5",
        "const a = 3 m / s",
        "const a = 3\tkm",
        "const a = 3\n m",
        "const a = 1e400",
        "const a = 1e+5 + 2E-3 + 4.5e6",
        "const a = - -x ^ -y ^ z",
        "const a = a < b < c",
        "const a = x in 0 .. 1 and y or z",
        "const a = (((x)))",
        "mission M { final { v = e[0, 0, 0] m/s } }",
        "const a = x // trailing\n// more\n",
        "model m { state r: vec3 [m] param p: scalar[kg*m^2] = 1 ; let q = 2 }",
        "model m { state r: vec3[m / s] }",
        "model m { state r: vector3 }",
        "def f(a, b = 2,) = a + b",
        "def f() = 1",
        "import \"a\\\"b\\\\c\\n\"",
        "import \"abc",
        "mission M { then minimize x subject to { during 0% .. 50% { a } b ; } }",
        "mission M { initial { r = [0, 0, 0] m   v = 1 } final { x = 3 furlongs } }",
        "mission M { model pm (g = 1) convexify lossless { a = 1 } horizon { step = 1 s } }",
        "mission M { guess { tf = 70 s } solver { max_iter = 10 } frame a = b input x = 2 }",
        "/// doc\nconst a = 1\n/// orphan",
        "\u{FEFF}const a = 1",
        "const a = 1\u{FEFF}\nconst b = 2",
        "",
        "  // only a comment",
        // Version 2 items.
        "table T(h: m) -> scalar { 0 m => 1  1 m => 2 }",
        "table T(x: 1, hold = zero,) -> vec2[m/s] { -1 => [0, 0]; - 0.5 => [1, 1] 3 => [2, 2] }",
        "table T(x: 1,) -> scalar { 0 => 1; 1 => 2; }",
        "table T(x: 1) -> scalar { 0 => 1 }",
        "table T(x: 1) -> scalar { }",
        "table T(x: m / s) -> scalar { 0 => 1 1 => 2 }",
        "table T(x: m/) -> scalar { 0 => 1 1 => 2 }",
        "table T(x: 1.5) -> scalar { 0 => 1 1 => 2 }",
        "table T(x: 1s) -> scalar { 0 => 1 1 => 2 }",
        "table T(x: kg*m^-2) -> scalar[kg] { 0 kg*m^-2 => 1 kg 1 kg*m^-2 => 2 kg }",
        "table T(x: m) -> scalar { 0 => a\n-5 => b }",
        "table T(x: m) -> scalar { 1e m => 1 2 => 3 }",
        "table T(x: m) -> scalar { .5 m => 1 2 => 3 }",
        "table T(x: m) -> scalar { x => 1 2 => 3 }",
        "table T(x: m) - > scalar { 0 => 1 2 => 3 }",
        "table T(x: m, hold) -> scalar { 0 => 1 2 => 3 }",
        "table T(x: m) -> vector3 { 0 => 1 2 => 3 }",
        "table T(x: m) -> scalar { 0 => 1 2 => 3 furlongs }",
        "simulation S { truth = 1 truth pm truth pm(a = 1) replan = 2 replan { every = 5 s } }",
        "simulation S { errors { a.b ~ normal(0, 1) per step per ~ u(1) per.x ~ u(2) } }",
        "simulation S { errors = 1 errors { } record = 2 record { fuel x = 3 y } }",
        "simulation S { record { a = 3  furlongs } }",
        "simulation S { record { a = [1, 2]  b } }",
        "simulation S { record { a = 3; b } }",
        "simulation S { errors { a ~ normal (0, 1) } }",
        "simulation S { errors { a. b ~ n(1) } }",
        "simulation S { errors { a ~ n(1) per } }",
        "simulation S { errors { a ~ n(1) per 3 } }",
        "simulation S { errors { a ~ 3 } }",
        "simulation S { control pid { kp = [1, 2, 3] } mission M step = 10 ms; }",
        "simulation S { control { kp = 1 } }",
        "simulation S { truth pm (g = 1) }",
        "simulation S { mission }",
        "campaign C { simulation S runs = 500 seed = 1 disperse { r0 ~ normal(r0, [1, 1, 1] m) } disperse = 3 }",
        "campaign C { simulation S; runs = 500; }",
        "campaign C { mission M }",
        "sweep W { mission M simulation S vary r0 by [-20 %, 20 %] vary = 1 vary x.y by 3 }",
        "sweep W { vary r0 [1, 2] }",
        "sweep W { vary r0 by }",
        "sweep W { vary by by 2 }",
        "sweep W { vary r0, v0 by [5 %] vary r0 , Lander.cd,x by 1 }",
        "sweep W { vary r0, by [5 %] }",
        "sweep W { vary r0 v0 by [5 %] }",
        "sweep W { vary r0,, v0 by 1 }",
        "/// doc\nsimulation S { /// a\nmission M errors { /// b\n x ~ n(1) } record { /// c\n fuel } }",
        "/// doc\ncampaign C { /// a\nruns = 1 disperse { /// b\n x ~ n(1) } }\n/// d\nsweep W { /// e\nvary a by 1 }",
        "table = 1",
        "const simulation = 1",
    ] {
        same(src).unwrap();
    }
}

fn fixtures() -> Vec<String> {
    corpus()
        .into_iter()
        .filter(|s| s.len() < 20_000 && parse(F, s).is_ok())
        .collect()
}

/// Pieces worth inserting: tokens of the language and the characters that break it.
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
    "or",
    "during",
    "mission",
    "x",
    " m ",
    "é",
    "\t",
    "\\",
    "<=",
    "<",
    "e",
    "3.",
    ".5",
    "_",
    "then",
    "to",
    "initial",
    "kg",
    "deg",
    "f(",
    "a = ",
    "[m/s]",
    "=>",
    "~",
    "->",
    "per",
    "table",
    "vary",
    "by",
    "errors {",
    "simulation",
];

fn apply(src: &str, edits: &[(bool, usize, usize)]) -> String {
    let mut s = src.to_string();
    for &(delete, at, n) in edits {
        let len = s.len().max(1);
        let mut a = at % len;
        while a > 0 && !s.is_char_boundary(a) {
            a -= 1;
        }
        let a = a.min(s.len());
        if delete {
            let mut b = (a + n % 8).min(s.len());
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn edited_files_read_the_same(
        which in any::<usize>(),
        edits in prop::collection::vec((any::<bool>(), any::<usize>(), any::<usize>()), 1..4),
    ) {
        let fx = fixtures();
        same(&apply(&fx[which % fx.len()], &edits))?;
    }

    #[test]
    fn token_soup_reads_the_same(
        head in 0usize..4,
        toks in prop::collection::vec(0usize..PIECES.len(), 0..24),
    ) {
        let mut src = ["const a = ", "mission M { subject to { ", "model m { let a = ", ""][head]
            .to_string();
        for t in toks {
            src += PIECES[t];
        }
        same(&src)?;
        src += " } }";
        same(&src)?;
    }
}

/// Byte offsets between two tokens of `src` (a space or a newline outside comments).
fn gaps(src: &str) -> Vec<usize> {
    let mut out = Vec::new();
    let mut in_comment = false;
    let b = src.as_bytes();
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            in_comment = false;
        } else if c == b'/' && b.get(i + 1) == Some(&b'/') {
            in_comment = true;
        }
        if !in_comment && (c == b' ' || c == b'\n') {
            out.push(i);
        }
    }
    out
}

/// Layout that keeps most files valid, so that the fast path (not pest) builds the tree.
const LAYOUT: &[&str] = &[
    " // c\n",
    "\n// own\n",
    "\n\n",
    "\n/// doc\n",
    "\t",
    " ;",
    "\r\n",
    " // trail \t\n",
    "\n/// a\n// b\n/// c\n",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn relaid_files_read_the_same(
        which in any::<usize>(),
        places in prop::collection::vec((any::<usize>(), 0usize..LAYOUT.len()), 1..6),
    ) {
        let fx = fixtures();
        let mut src = fx[which % fx.len()].clone();
        for (at, piece) in places {
            let g = gaps(&src);
            if g.is_empty() {
                break;
            }
            src.insert_str(g[at % g.len()], LAYOUT[piece]);
        }
        same_and_fast(&src)?;
    }
}
