//! Parse of a generated 1,000-line mission file (`cargo bench -p descent-dsl --bench parse`).
//! The generator (`common/mission.rs`) is shared with `compiler/benches/check.rs`. Target:
//! parse + check of such a file well under 10 ms in release. Also the recovering parse of the
//! same file with ten syntax errors (nine broken consts, one broken constraint in the mission):
//! what the checker and an editor pay for a file being edited.

use criterion::{criterion_group, Criterion};

#[path = "common/mission.rs"]
mod mission;
use mission::generated;

fn bench(c: &mut Criterion) {
    let src = generated(1000);
    let parsed = dsl::parse(dsl::FileId(1), &src);
    assert!(parsed.is_ok(), "{:#?}", parsed.err());
    eprintln!(
        "generated mission: {} lines, {} bytes",
        src.lines().count(),
        src.len()
    );
    c.bench_function("parse 1000-line mission", |b| {
        b.iter(|| dsl::parse(dsl::FileId(1), std::hint::black_box(&src)).is_ok())
    });
    let broken = with_errors(&src);
    let (_, ds) = dsl::parse_recovering(dsl::FileId(1), &broken);
    assert_eq!(ds.len(), 10, "{ds:#?}");
    c.bench_function("parse_recovering 1000-line mission, 10 errors", |b| {
        b.iter(|| {
            dsl::parse_recovering(dsl::FileId(1), std::hint::black_box(&broken))
                .1
                .len()
        })
    });
}

/// The generated mission with ten syntax errors: `const c… = … +` with its right side gone in
/// nine consts spread over the file, and one constraint `norm(v) <= (90 m/s` without its `)`.
fn with_errors(src: &str) -> String {
    let consts: Vec<usize> = src.match_indices("\nconst c").map(|(i, _)| i + 1).collect();
    let mut out = src.to_string();
    // From the end, so that earlier offsets stay valid.
    if let Some(at) = out.rfind("    norm(v) <= ") {
        let end = at + out[at..].find('\n').unwrap_or(0);
        out.replace_range(at..end, "    norm(v) <= (90 m/s");
    }
    for k in (1..10).rev() {
        let line = consts[k * consts.len() / 10];
        let end = line + out[line..].find('\n').unwrap_or(0);
        let cut = line + out[line..end].rfind('*').unwrap_or(end - line);
        out.replace_range(cut..end, "* ");
    }
    out
}

criterion_group!(benches, bench);

/// `PARSE_ONCE=N` parses the mission N times and exits without criterion, for instruction
/// counts that do not depend on the machine's load:
/// `PARSE_ONCE=10 valgrind --tool=callgrind target/release/deps/parse-…`; with
/// `PARSE_RECOVERING=1` too, the recovering parse of the file with ten errors; with
/// `PARSE_PEST=1`, the parse by pest alone (no fast path).
fn main() {
    if let Some(n) = std::env::var("PARSE_ONCE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let src = generated(1000);
        if std::env::var("PARSE_PEST").is_ok() {
            let ok = (0..n)
                .filter(|_| {
                    dsl::parse::parse_reference(dsl::FileId(1), std::hint::black_box(&src)).is_ok()
                })
                .count();
            println!("{ok}/{n} pest parses ok, {} bytes", src.len());
            return;
        }
        if std::env::var("PARSE_RECOVERING").is_ok() {
            let broken = with_errors(&src);
            let errors: usize = (0..n)
                .map(|_| {
                    dsl::parse_recovering(dsl::FileId(1), std::hint::black_box(&broken))
                        .1
                        .len()
                })
                .sum();
            println!(
                "{errors} errors in {n} recovering parses, {} bytes",
                broken.len()
            );
            return;
        }
        let ok = (0..n)
            .filter(|_| dsl::parse(dsl::FileId(1), std::hint::black_box(&src)).is_ok())
            .count();
        println!("{ok}/{n} parses ok, {} bytes", src.len());
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
