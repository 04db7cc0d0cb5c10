//! Every code block of README.md and docs/language.md is an example that does what the text
//! around it says, run through the `descent` binary as a reader would run it.
//!
//! A block's fence info string says what it is (docs/language.md, "About the examples"):
//!
//! - `sh`, `text`, `json`: not a program. `sh` blocks are the commands `.ci/run` runs; `text`
//!   is output shown as an illustration; a `json` block must parse as JSON.
//! - `descent`: a whole file. It checks with exactly the codes listed after the word, each at
//!   least once (`descent W0201`: that warning and nothing else; no code: no diagnostic at all). Imports resolve
//!   as in `missions/` (beside a copy of `missions/lib/`).
//! - `descent continue`: appended to the document's previous `descent` block(s); the joined
//!   file is what is checked (the README's tour is three blocks of one file).
//! - `descent … solve`: the file's mission also solves with status `optimal`; the numbers the
//!   text states are checked by the tests below.
//! - `descent … after=PATH`: appended to the shipped file `PATH` (the items of §13 name the
//!   quickstart's mission, body and vehicle).
//! - `descent fragment=mission`: statements of a mission, checked inside [`FRAGMENT_MISSION`].
//! - `descent prelude`: a part of the prelude, verbatim (`descent prelude` prints it).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const README: &str = include_str!("../../README.md");
const LANGUAGE: &str = include_str!("../../docs/language.md");

/// The mission a `descent fragment=mission` block is put into (before its closing brace).
const FRAGMENT_MISSION: &str = "mission Fragment {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [2000, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize integral(norm(T))
    subject to { norm(T) <= 20 kN }
    horizon { nodes = 30   time = 60 s }
    convexify successive
";

#[derive(Debug, Clone)]
struct Block {
    /// 1-based line of the opening fence.
    line: usize,
    info: Vec<String>,
    text: String,
}

impl Block {
    fn lang(&self) -> &str {
        self.info.first().map(String::as_str).unwrap_or("")
    }
    fn has(&self, word: &str) -> bool {
        self.info.iter().skip(1).any(|w| w == word)
    }
    fn value(&self, key: &str) -> Option<&str> {
        self.info
            .iter()
            .skip(1)
            .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))
    }
    /// The diagnostic codes the block lists (`E0219`, `W0201`).
    fn codes(&self) -> Vec<String> {
        let mut c: Vec<String> = self
            .info
            .iter()
            .skip(1)
            .filter(|w| is_code(w))
            .cloned()
            .collect();
        c.sort();
        c.dedup();
        c
    }
}

fn is_code(w: &str) -> bool {
    w.len() == 5
        && (w.starts_with('E') || w.starts_with('W'))
        && w[1..].bytes().all(|b| b.is_ascii_digit())
}

/// The fenced blocks of a Markdown text (``` fences at the start of a line).
fn blocks(doc: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, line) in doc.lines().enumerate() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => {
                open = Some(Block {
                    line: i + 1,
                    info: info.split_whitespace().map(String::from).collect(),
                    text: String::new(),
                })
            }
            (Some(_), Some("")) => out.extend(open.take()),
            (Some(b), _) => {
                b.text.push_str(line);
                b.text.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "an unclosed code block");
    out
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

fn descent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("run descent")
}

/// A file in a fresh directory beside a copy of `missions/lib/` (so that its imports resolve as
/// they would in `missions/`), removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(doc: &str, line: usize, text: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("descent-doc-{doc}-{line}-{}", std::process::id()));
        let lib = dir.join("lib");
        std::fs::create_dir_all(&lib).expect("scratch dir");
        for entry in std::fs::read_dir(root().join("missions/lib")).expect("missions/lib") {
            let from = entry.expect("entry").path();
            let to = lib.join(from.file_name().expect("a file name"));
            std::fs::copy(&from, to).expect("copy missions/lib");
        }
        let path = dir.join("example.descent");
        std::fs::write(&path, text).expect("write the example");
        Scratch(path)
    }
    fn path(&self) -> &str {
        self.0.to_str().expect("utf-8 path")
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if let Some(dir) = self.0.parent() {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

/// The codes `descent check` gives for a file, sorted.
fn check_codes(file: &Scratch) -> Vec<String> {
    let out = descent(&["check", "--format", "json", file.path()]);
    let text = String::from_utf8_lossy(&out.stdout);
    let value: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("check --format json is not JSON ({e}): {text}"));
    let mut codes: Vec<String> = value
        .as_array()
        .expect("an array")
        .iter()
        .filter_map(|d| d["code"].as_str().map(String::from))
        .collect();
    codes.sort();
    codes.dedup();
    codes
}

/// `descent solve --json` of a file: the report.
fn solve_json(file: &Scratch) -> serde_json::Value {
    let out = descent(&["solve", "--json", file.path()]);
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("solve --json is not one JSON object ({e}): {text}"))
}

/// The files a document's `descent` blocks make, with the block that completes each.
fn files(doc: &str) -> Vec<(Block, String)> {
    let mut out: Vec<(Block, String)> = Vec::new();
    for b in blocks(doc).into_iter().filter(|b| b.lang() == "descent") {
        if b.has("continue") {
            let (last, text) = out.last_mut().expect("`descent continue` after a block");
            text.push('\n');
            text.push_str(&b.text);
            *last = b;
        } else {
            out.push((b.clone(), b.text.clone()));
        }
    }
    out
}

/// Checks every block of `doc` as its marker says; returns how many were checked.
fn check_document(name: &str, doc: &str) -> usize {
    let all = blocks(doc);
    let known = ["", "sh", "text", "json", "descent"];
    for b in &all {
        assert!(
            known.contains(&b.lang()),
            "{name}:{}: unknown block language `{}`",
            b.line,
            b.lang()
        );
        assert!(
            b.lang() != "" || b.text.trim().is_empty(),
            "{name}:{}: a code block without a marker (descent, sh, text or json)",
            b.line
        );
        if b.lang() == "json" {
            serde_json::from_str::<serde_json::Value>(&b.text)
                .unwrap_or_else(|e| panic!("{name}:{}: not JSON: {e}", b.line));
        }
    }
    let prelude = String::from_utf8_lossy(&descent(&["prelude"]).stdout).into_owned();
    let mut n = 0;
    for (b, text) in files(doc) {
        let at = format!("{name}:{}", b.line);
        n += 1;
        if b.has("prelude") {
            assert!(prelude.contains(text.trim()), "{at}: not in the prelude");
            continue;
        }
        let text = match (b.value("fragment"), b.value("after")) {
            (Some("mission"), None) => format!("{FRAGMENT_MISSION}{text}}}\n"),
            (None, Some(path)) => {
                let base = std::fs::read_to_string(root().join(path))
                    .unwrap_or_else(|e| panic!("{at}: {path}: {e}"));
                format!("{base}\n{text}")
            }
            (None, None) => text,
            other => panic!("{at}: unknown marker {other:?}"),
        };
        let file = Scratch::new(name, b.line, &text);
        assert_eq!(check_codes(&file), b.codes(), "{at}: check of\n{text}");
        if b.has("solve") {
            let report = solve_json(&file);
            assert_eq!(report["status"], "optimal", "{at}: {report:#}");
        }
    }
    n
}

#[test]
fn readme_blocks_do_what_the_text_says() {
    assert!(check_document("README", README) >= 1);
}

#[test]
fn language_manual_blocks_do_what_the_text_says() {
    assert!(check_document("language", LANGUAGE) >= 5);
}

/// The README's tour file (its three `descent` blocks joined).
fn readme_tour() -> String {
    let (b, text) = files(README).pop().expect("the tour");
    assert!(b.has("solve"), "the tour's last block solves");
    text
}

/// The tour's numbers as the README states them, against the solve and against Fig. 7: the
/// tour is Fig. 7 (missions/quickstart.descent, the same lander, start and target) plus a ridge,
/// so Fig. 7's fuel is a lower bound on the tour's (a relaxation: fewer constraints), within
/// the 1e-5 relative accuracy the checks hold.
#[test]
fn readme_tour_solves_with_the_numbers_it_states() {
    let stated = "lands it in 78 s on 398.69 kg of fuel, 0.56 kg\nmore than Fig. 7 itself";
    assert!(README.contains(stated), "the README states: {stated}");
    let tour = Scratch::new("tour", 0, &readme_tour());
    let report = solve_json(&tour);
    assert_eq!(report["status"], "optimal", "{report:#}");
    assert_eq!(report["tf"], 78.0);
    let fuel = report["outputs"]["fuel"].as_f64().expect("fuel");
    assert!((fuel - 398.69).abs() < 0.005, "fuel {fuel}");

    let fig7 = std::fs::read_to_string(root().join("missions/quickstart.descent")).expect("read");
    let fig7 = Scratch::new("fig7", 0, &fig7);
    let base = solve_json(&fig7);
    assert_eq!(base["status"], "optimal", "{base:#}");
    let base_fuel = base["outputs"]["fuel"].as_f64().expect("fuel");
    assert!(
        fuel >= base_fuel * (1.0 - 1e-5),
        "{fuel} vs Fig. 7 {base_fuel}"
    );
    assert!(
        (fuel - base_fuel - 0.56).abs() < 0.005,
        "{fuel} - {base_fuel}"
    );
}

/// "with `12 deg` the answer is `infeasible` (E0601, exit 2)".
#[test]
fn readme_tour_with_a_12_degree_ridge_is_proven_infeasible() {
    let steep = readme_tour().replace("glide_slope(r, 2 deg, apex", "glide_slope(r, 12 deg, apex");
    assert!(README.contains("with `12 deg` the answer is\n`infeasible` (E0601, exit 2)"));
    let file = Scratch::new("tour12", 0, &steep);
    let out = descent(&["solve", "--json", file.path()]);
    assert_eq!(out.status.code(), Some(2));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(report["status"], "infeasible");
    let codes: Vec<&str> = report["diagnostics"]
        .as_array()
        .expect("diagnostics")
        .iter()
        .filter_map(|d| d["code"].as_str())
        .collect();
    assert!(codes.contains(&"E0601"), "{codes:?}");
}

/// §10's Hop6dof: "It converges with the default settings in 29 iterations (109.5930 kg of
/// fuel, tf = 24.16 s)" — within the default limit.
#[test]
fn manual_hop6dof_converges_with_the_default_limit_as_stated() {
    let stated = "It converges with the default settings in 29\niterations (109.5930 kg of fuel, tf = 24.16 s)";
    assert!(LANGUAGE.contains(stated), "the manual states: {stated}");
    let (b, text) = files(LANGUAGE)
        .into_iter()
        .find(|(_, t)| t.contains("mission Hop6dof"))
        .expect("the Hop6dof block");
    assert!(!text.contains("iterations ="), "the default limit: {text}");
    let file = Scratch::new("language", b.line, &text);
    let report = solve_json(&file);
    assert_eq!(report["status"], "optimal", "{report:#}");
    assert_eq!(report["iterations"]["outer"], 29, "{report:#}");
    let fuel = report["outputs"]["fuel"].as_f64().expect("fuel");
    assert!((fuel - 109.5930).abs() < 5e-5, "fuel {fuel}");
    let tf = report["tf"].as_f64().expect("tf");
    assert!((tf - 24.16).abs() < 5e-3, "tf {tf}");
}
