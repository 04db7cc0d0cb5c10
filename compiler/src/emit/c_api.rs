//! `descent emit --c-api`: a C ABI over an emitted crate's Rust API, so that C or C++ flight
//! software links the solver (`staticlib` or `cdylib`) and calls it through a header.
//!
//! Both methods' crates have the same Rust surface — `Inputs::from_flat` (the inputs flat in
//! declaration order, SI), `N_P`/`N_X`/`N_U`, `Solver::new`/`Solver::solve`, a `Solution`
//! with `status`, `tf`, `nodes`, `objective`, `t`, `x`, `u`, and an `Error` whose
//! `Infeasible` and `Input` variants are named alike — so the ABI is one layer written for
//! either: `src/c_api.rs` (the `extern "C"` functions, no panic across the boundary),
//! `include/<crate>.h` (the declarations, the input layout with units, the return codes),
//! `c/example.c` (a C program solving at the file's inputs or at inputs read from stdin),
//! and `tests/c_api.rs` (the functions called as C calls them, against `Solver::solve`).
//! compiler/tests/emit_c_api.rs builds the library and the example with the system's C
//! compiler and compares the C program's numbers with the Rust API's.

use std::fmt::Write as _;

use super::krate::unit;
use super::File;
use crate::ir::Mission;

/// The crate type line `Cargo.toml` gets: the Rust library (for the crate's own tests and
/// Rust users), a static archive and a shared object for C.
const LIB_TOML: &str = "[lib]\ncrate-type = [\"rlib\", \"staticlib\", \"cdylib\"]\n\n";

/// Adds the C ABI to a crate's `files` (made by either method's generator): the four files
/// above, `pub mod c_api;` in `src/lib.rs`, the crate types in `Cargo.toml`, and a section
/// of `README.md`.
pub(super) fn add(
    files: &mut Vec<File>,
    mission: &Mission,
    crate_name: &str,
    file_name: &str,
    lossless: bool,
) {
    let prefix = crate_name.replace('-', "_");
    for f in files.iter_mut() {
        match f.path.to_str() {
            Some("Cargo.toml") => {
                if let Some(at) = f.text.find("[dependencies]") {
                    f.text.insert_str(at, LIB_TOML);
                }
            }
            Some("src/lib.rs") => {
                let _ = write!(
                    f.text,
                    "\n/// The C ABI (`descent emit --c-api`), declared by `include/{prefix}.h`.\npub mod c_api;\n"
                );
            }
            Some("README.md") => f.text.push_str(&readme_section(&prefix)),
            _ => {}
        }
    }
    files.push(File {
        path: "src/c_api.rs".into(),
        text: rust_code(&prefix, file_name, mission, lossless),
    });
    files.push(File {
        path: format!("include/{prefix}.h").into(),
        text: header(mission, &prefix, file_name),
    });
    files.push(File {
        path: "c/example.c".into(),
        text: example_c(&prefix),
    });
    files.push(File {
        path: "tests/c_api.rs".into(),
        text: tests_rs(&prefix),
    });
}

/// `src/c_api.rs`.
fn rust_code(prefix: &str, file_name: &str, mission: &Mission, lossless: bool) -> String {
    let p = prefix.to_ascii_uppercase();
    let defaults = mission
        .inputs
        .iter()
        .flat_map(|i| i.value.data.iter().map(|x| format!("{x:?}_f64")))
        .collect::<Vec<_>>()
        .join(", ");
    // The rest of each method's `Error`, named (a new variant is then a compile error here,
    // not a silent code): inputs a lossless lowering or search bracket refuses are the
    // caller's; a failed solve or subproblem setup is no solution.
    // One function per array of the last solution: (its C name's suffix, the `Solution`
    // field, what it holds).
    let arrays = [
        (
            "objective",
            "objective",
            "Each stage's objective of the last solution (SI).".to_string(),
        ),
        (
            "times",
            "t",
            "The node times of the last solution, s (`nodes` of them).".to_string(),
        ),
        (
            "states",
            "x",
            format!(
                "The states of the last solution, node-major (`{p}_N_STATES` per node, the\n\
                 /// model's declaration order, SI)."
            ),
        ),
        (
            "controls",
            "u",
            format!(
                "The controls of the last solution, node-major (`{p}_N_CONTROLS` per node,\n\
                 /// SI)."
            ),
        ),
    ];
    let copies: String = arrays
        .iter()
        .map(|(suffix, field, what)| {
            format!(
                "/// {what}\n\
                 /// Copied into `out` (up to `len`): how many there are (0 without a solution).\n\
                 ///\n\
                 /// # Safety\n\
                 /// `solver` is null or from `{prefix}_new`; `out` is null or points to `len` \
                 doubles.\n\
                 #[no_mangle]\n\
                 pub unsafe extern \"C\" fn {prefix}_{suffix}(solver: *const Handle, out: *mut f64, len: usize) -> usize {{\n\
                 \x20   // SAFETY: the caller's contract, passed on.\n\
                 \x20   unsafe {{ last(solver) }}.map_or(0, |s| unsafe {{ copy_out(&s.{field}, out, len) }})\n\
                 }}\n\n"
            )
        })
        .collect();
    let other_errors = if lossless {
        format!(
            "                Error::Lower(_) | Error::BadBracket(_) => {p}_INPUT_ERROR,\n\
             \x20               Error::NoSolution {{ .. }} => {p}_NO_SOLUTION,\n"
        )
    } else {
        format!("                Error::Setup(_) => {p}_NO_SOLUTION,\n")
    };
    format!(
        r##"//! The C ABI of the solver of `{mission}` ({file_name}), declared by `include/{prefix}.h`:
//! a solver behind an opaque pointer, a solve from the inputs flat in declaration order (SI),
//! a summary struct, and copies of the last solution's arrays and of the last error's message.
//! No panic crosses the boundary (a panic inside a solve is the code `{P}_PANIC`), and every
//! pointer is checked for null.

use std::panic::{{catch_unwind, AssertUnwindSafe}};

use runtime::ReportStatus;

use crate::{{Error, Inputs, Solution, Solver, N_P}};

/// A solve gave a solution (its status is in the summary).
pub const {P}_SOLVED: i32 = 0;
/// Proven infeasible at these inputs: a checked certificate (`Error::Infeasible`).
pub const {P}_INFEASIBLE: i32 = 1;
/// No solution, and no proof that there is none.
pub const {P}_NO_SOLUTION: i32 = 2;
/// An input is not a finite number or is out of its physical range.
pub const {P}_INPUT_ERROR: i32 = 3;
/// A null pointer, or not `{P}_N_INPUTS` inputs.
pub const {P}_BAD_CALL: i32 = -1;
/// The solve panicked (a defect of the solver: please report it); the solver is dropped
/// from use (every later call on it is `{P}_BAD_CALL`).
pub const {P}_PANIC: i32 = -2;

/// The status of a solution, as `descent solve --json` words it.
pub const {P}_OPTIMAL: i32 = 0;
pub const {P}_INACCURATE: i32 = 1;
pub const {P}_MAX_ITERATIONS: i32 = 2;
pub const {P}_FAILED: i32 = 3;
pub const {P}_STATUS_INFEASIBLE: i32 = 4;

/// What a solve tells at once; the arrays are copied out by `{prefix}_objective`,
/// `{prefix}_times`, `{prefix}_states` and `{prefix}_controls`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Summary {{
    /// `{P}_OPTIMAL`, … (meaningful when the solve returned `{P}_SOLVED`).
    pub status: i32,
    /// Time of flight, s.
    pub tf: f64,
    pub nodes: usize,
    /// Lexicographic stages: the length of the objective array.
    pub stages: usize,
    /// The first stage's objective, in its units (SI).
    pub objective: f64,
}}

/// The solver behind the C pointer: the crate's [`Solver`], the last solution and the last
/// error's message (NUL-free).
pub struct Handle {{
    solver: Solver,
    last: Option<Solution>,
    message: String,
    poisoned: bool,
}}

fn status_code(s: ReportStatus) -> i32 {{
    match s {{
        ReportStatus::Optimal => {P}_OPTIMAL,
        ReportStatus::Inaccurate => {P}_INACCURATE,
        ReportStatus::MaxIterations => {P}_MAX_ITERATIONS,
        ReportStatus::Failed => {P}_FAILED,
        ReportStatus::Infeasible => {P}_STATUS_INFEASIBLE,
    }}
}}

/// A new solver at the file's solver settings (its structures are built at the first solve
/// that needs them). Free it with `{prefix}_free`.
#[no_mangle]
pub extern "C" fn {prefix}_new() -> *mut Handle {{
    match catch_unwind(Solver::new) {{
        Ok(solver) => Box::into_raw(Box::new(Handle {{
            solver,
            last: None,
            message: String::new(),
            poisoned: false,
        }})),
        Err(_) => std::ptr::null_mut(),
    }}
}}

/// Frees a solver made by `{prefix}_new` (null is ignored).
///
/// # Safety
/// `solver` is null or a pointer from `{prefix}_new` not freed before.
#[no_mangle]
pub unsafe extern "C" fn {prefix}_free(solver: *mut Handle) {{
    if !solver.is_null() {{
        // SAFETY: from `Box::into_raw` in `{prefix}_new`, freed once (the caller's contract).
        drop(unsafe {{ Box::from_raw(solver) }});
    }}
}}

/// The file's input values, flat in declaration order (SI).
pub const DEFAULT_INPUTS: [f64; N_P] = [{defaults}];

/// Writes the file's input values (flat, SI) into `inputs`: `{P}_SOLVED` (0), or
/// `{P}_BAD_CALL` unless `len` is `{P}_N_INPUTS`.
///
/// # Safety
/// `inputs` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn {prefix}_default_inputs(inputs: *mut f64, len: usize) -> i32 {{
    if inputs.is_null() || len != N_P {{
        return {P}_BAD_CALL;
    }}
    // SAFETY: non-null, `len` doubles (the caller's contract).
    unsafe {{ std::slice::from_raw_parts_mut(inputs, len) }}.copy_from_slice(&DEFAULT_INPUTS);
    {P}_SOLVED
}}

/// Solves at `inputs` (`len` = `{P}_N_INPUTS` doubles, flat in declaration order, SI; the
/// header lists them). Returns `{P}_SOLVED` with `out` filled, or why not (the message:
/// `{prefix}_last_error`). The solution stays readable until the next solve.
///
/// # Safety
/// `solver` is null or from `{prefix}_new`; `inputs` is null or points to `len` readable
/// doubles; `out` is null or points to a writable `{prefix}_summary`.
#[no_mangle]
pub unsafe extern "C" fn {prefix}_solve(
    solver: *mut Handle,
    inputs: *const f64,
    len: usize,
    out: *mut Summary,
) -> i32 {{
    if solver.is_null() || inputs.is_null() || out.is_null() {{
        return {P}_BAD_CALL;
    }}
    // SAFETY: non-null and from `{prefix}_new` (the caller's contract).
    let handle = unsafe {{ &mut *solver }};
    if handle.poisoned {{
        return {P}_BAD_CALL;
    }}
    handle.last = None;
    handle.message.clear();
    if len != N_P {{
        handle.message = format!("{{len}} inputs given, {{N_P}} expected");
        return {P}_BAD_CALL;
    }}
    // SAFETY: non-null, `len` doubles (the caller's contract).
    let values = unsafe {{ std::slice::from_raw_parts(inputs, len) }};
    let Some(inputs) = Inputs::from_flat(values) else {{
        return {P}_BAD_CALL;
    }};
    let solved = catch_unwind(AssertUnwindSafe(|| handle.solver.solve(&inputs)));
    let (code, summary) = match solved {{
        Ok(Ok(s)) => {{
            let summary = Summary {{
                status: status_code(s.status),
                tf: s.tf,
                nodes: s.nodes,
                stages: s.objective.len(),
                objective: s.objective.first().copied().unwrap_or(f64::NAN),
            }};
            handle.last = Some(s);
            ({P}_SOLVED, summary)
        }}
        Ok(Err(e)) => {{
            handle.message = e.to_string().replace('\0', " ");
            let code = match e {{
                Error::Infeasible {{ .. }} => {P}_INFEASIBLE,
                Error::Input {{ .. }} => {P}_INPUT_ERROR,
{other_errors}            }};
            (code, Summary::default())
        }}
        Err(_) => {{
            handle.poisoned = true;
            handle.message = "the solver panicked".into();
            ({P}_PANIC, Summary::default())
        }}
    }};
    // SAFETY: non-null, a writable summary (the caller's contract).
    unsafe {{ *out = summary }};
    code
}}

/// Copies `from` into `out` (up to `len` doubles): how many there are (call with `len` = 0 to
/// learn the size).
///
/// # Safety
/// `out` is null (then nothing is copied) or points to `len` writable doubles.
unsafe fn copy_out(from: &[f64], out: *mut f64, len: usize) -> usize {{
    if !out.is_null() {{
        let n = len.min(from.len());
        // SAFETY: `n` ≤ `len` writable doubles (the caller's contract).
        unsafe {{ std::ptr::copy_nonoverlapping(from.as_ptr(), out, n) }};
    }}
    from.len()
}}

/// The last solution of `solver`, if any.
///
/// # Safety
/// `solver` is null or from `{prefix}_new`, alive while the reference is used.
unsafe fn last<'a>(solver: *const Handle) -> Option<&'a Solution> {{
    // SAFETY: the caller's contract.
    unsafe {{ solver.as_ref() }}.and_then(|h| h.last.as_ref())
}}

{copies}/// The last solve's error message, NUL-terminated, truncated to `len` bytes with the NUL:
/// its length without the NUL (0 after a solution).
///
/// # Safety
/// `solver` is null or from `{prefix}_new`; `out` is null or points to `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn {prefix}_last_error(
    solver: *const Handle,
    out: *mut std::ffi::c_char,
    len: usize,
) -> usize {{
    // SAFETY: null or from `{prefix}_new` (the caller's contract).
    let Some(handle) = (unsafe {{ solver.as_ref() }}) else {{
        return 0;
    }};
    let bytes = handle.message.as_bytes();
    if !out.is_null() && len > 0 {{
        let n = bytes.len().min(len - 1);
        // SAFETY: `n + 1` ≤ `len` writable bytes (the caller's contract).
        unsafe {{
            std::ptr::copy_nonoverlapping(bytes.as_ptr().cast(), out, n);
            *out.add(n) = 0;
        }}
    }}
    bytes.len()
}}
"##,
        P = p,
        mission = mission.name,
    )
}

/// `include/<crate>.h`.
fn header(mission: &Mission, prefix: &str, file_name: &str) -> String {
    let p = prefix.to_ascii_uppercase();
    let mut layout = String::new();
    let mut at = 0;
    for input in &mission.inputs {
        let n = input.value.shape.len();
        let _ = writeln!(
            layout,
            " *   [{at}..{}) {} ({} entr{}, {}; the file's value: {})",
            at + n,
            input.name,
            n,
            if n == 1 { "y" } else { "ies" },
            unit(input.dim),
            input
                .value
                .data
                .iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        at += n;
    }
    let width = |xs: &[crate::ir::Var]| xs.iter().map(|v| v.shape.len()).sum::<usize>();
    let (nx, nu) = (width(&mission.model.states), width(&mission.model.controls));
    let names = |xs: &[crate::ir::Var]| {
        xs.iter()
            .map(|v| match v.shape.len() {
                1 => format!("{} ({})", v.name, unit(v.dim)),
                n => format!("{}[{n}] ({})", v.name, unit(v.dim)),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        r##"/* The C ABI of the solver of mission `{mission}` ({file_name}), emitted by
 * `descent emit --c-api` (emit again rather than edit). Link the crate's static library
 * (`cargo build --release`: target/release/lib{prefix}.a, with -lm -lpthread -ldl) or its
 * shared object (lib{prefix}.so). c/example.c shows a call. */
#ifndef {p}_H
#define {p}_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {{
#endif

/* The inputs, flat in declaration order (SI; matrices row-major):
{layout} */
#define {p}_N_INPUTS {at}
/* States per node: {states}. */
#define {p}_N_STATES {nx}
/* Controls per node: {controls}. */
#define {p}_N_CONTROLS {nu}

/* What {prefix}_solve returns. */
#define {p}_SOLVED 0        /* a solution: its status is in the summary */
#define {p}_INFEASIBLE 1    /* proven infeasible at these inputs (a checked certificate) */
#define {p}_NO_SOLUTION 2   /* no solution, and no proof that there is none */
#define {p}_INPUT_ERROR 3   /* an input not finite or out of its physical range */
#define {p}_BAD_CALL (-1)   /* a null pointer, or not {p}_N_INPUTS inputs */
#define {p}_PANIC (-2)      /* the solver failed internally; this solver is unusable */

/* The status of a solution, as `descent solve --json` words it. */
#define {p}_OPTIMAL 0          /* the user's constraints hold at the nodes, dynamics propagate */
#define {p}_INACCURATE 1       /* a post-solve check failed: not a trajectory of the mission */
#define {p}_MAX_ITERATIONS 2
#define {p}_FAILED 3
#define {p}_STATUS_INFEASIBLE 4

typedef struct {prefix} {prefix};

typedef struct {{
    int status;       /* {p}_OPTIMAL, ... */
    double tf;        /* time of flight, s */
    size_t nodes;
    size_t stages;    /* lexicographic stages: the objective array's length */
    double objective; /* the first stage's objective (SI) */
}} {prefix}_summary;

/* A solver (NULL if it could not be made); the program structures are built at the first
 * solve that needs them and kept. Not thread-safe: one solver per thread. */
{prefix} *{prefix}_new(void);
void {prefix}_free({prefix} *solver);

/* The file's input values into inputs[len], len = {p}_N_INPUTS. */
int {prefix}_default_inputs(double *inputs, size_t len);

/* Solves at inputs[len]; fills *out on {p}_SOLVED. */
int {prefix}_solve({prefix} *solver, const double *inputs, size_t len, {prefix}_summary *out);

/* The last solution's arrays, copied into out[len] (as many as fit): each returns how many
 * there are (0 without a solution), so a call with len = 0 gives the size. */
size_t {prefix}_objective(const {prefix} *solver, double *out, size_t len);
size_t {prefix}_times(const {prefix} *solver, double *out, size_t len);    /* nodes */
size_t {prefix}_states(const {prefix} *solver, double *out, size_t len);   /* nodes x N_STATES */
size_t {prefix}_controls(const {prefix} *solver, double *out, size_t len); /* nodes x N_CONTROLS */

/* The last error's message into out[len], NUL-terminated: its length without the NUL. */
size_t {prefix}_last_error(const {prefix} *solver, char *out, size_t len);

#ifdef __cplusplus
}}
#endif

#endif /* {p}_H */
"##,
        mission = mission.name,
        states = names(&mission.model.states),
        controls = names(&mission.model.controls),
    )
}

/// `c/example.c`: solves at the file's inputs, or at each line of stdin (the inputs flat),
/// printing `solved STATUS TF NODES | objective… | x… | u…` (`%.17g`, exact) or the code.
fn example_c(prefix: &str) -> String {
    let p = prefix.to_ascii_uppercase();
    format!(
        r##"/* Solves the mission from C: at the file's inputs (no arguments), or at each line of
 * stdin (`-`: {p}_N_INPUTS numbers a line). Build (from the crate's root):
 *   cargo build --release
 *   cc c/example.c -Iinclude target/release/lib{prefix}.a -lm -lpthread -ldl -o example
 * Prints `solved STATUS TF NODES | objective... | states... | controls...` per solve
 * (%.17g: the doubles exactly), or `infeasible`, `no_solution`, `error CODE MESSAGE`. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "{prefix}.h"

static void print_all(const char *sep, const double *xs, size_t n) {{
    printf("%s", sep);
    for (size_t i = 0; i < n; i++) printf("%s%.17g", i ? " " : "", xs[i]);
}}

static int solve_and_print({prefix} *solver, const double *inputs) {{
    {prefix}_summary s;
    int code = {prefix}_solve(solver, inputs, {p}_N_INPUTS, &s);
    if (code == {p}_INFEASIBLE) {{ printf("infeasible\n"); return 0; }}
    if (code == {p}_NO_SOLUTION) {{ printf("no_solution\n"); return 0; }}
    if (code != {p}_SOLVED) {{
        char message[512];
        {prefix}_last_error(solver, message, sizeof message);
        printf("error %d %s\n", code, message);
        return code == {p}_PANIC;
    }}
    size_t nx = {prefix}_states(solver, NULL, 0), nu = {prefix}_controls(solver, NULL, 0);
    double *objective = malloc(s.stages * sizeof(double));
    double *x = malloc(nx * sizeof(double)), *u = malloc(nu * sizeof(double));
    if (!objective || !x || !u) return 1;
    {prefix}_objective(solver, objective, s.stages);
    {prefix}_states(solver, x, nx);
    {prefix}_controls(solver, u, nu);
    static const char *words[] = {{"Optimal", "Inaccurate", "MaxIterations", "Failed", "Infeasible"}};
    printf("solved %s %.17g %zu", words[s.status], s.tf, s.nodes);
    print_all(" | ", objective, s.stages);
    print_all(" | ", x, nx);
    print_all(" | ", u, nu);
    printf("\n");
    free(objective);
    free(x);
    free(u);
    return 0;
}}

int main(int argc, char **argv) {{
    {prefix} *solver = {prefix}_new();
    if (!solver) return 1;
    double inputs[{p}_N_INPUTS + 1]; /* + 1: a mission may have no inputs */
    int failed = 0;
    if (argc > 1 && strcmp(argv[1], "-") == 0) {{
        char line[8192];
        while (fgets(line, sizeof line, stdin)) {{
            /* One solve per line: its numbers are the inputs, flat. */
            char *at = line, *end;
            size_t k = 0;
            for (; k < {p}_N_INPUTS; k++, at = end) {{
                inputs[k] = strtod(at, &end);
                if (end == at) break;
            }}
            if (k < {p}_N_INPUTS) {{
                printf("bad_line\n");
                continue;
            }}
            failed |= solve_and_print(solver, inputs);
        }}
    }} else {{
        {prefix}_default_inputs(inputs, {p}_N_INPUTS);
        failed = solve_and_print(solver, inputs);
    }}
    {prefix}_free(solver);
    return failed;
}}
"##
    )
}

/// `tests/c_api.rs`: the functions called as C calls them, against `Solver::solve`.
fn tests_rs(prefix: &str) -> String {
    let p = prefix.to_ascii_uppercase();
    format!(
        r##"//! The C ABI (`src/c_api.rs`) called as C calls it, against the Rust API's answer.

use {prefix}::c_api::*;
use {prefix}::{{Inputs, Solver, N_P}};

#[test]
fn a_c_solve_gives_the_rust_solve_bit_for_bit() {{
    let mut inputs = [0.0; N_P];
    // SAFETY: a buffer of N_P doubles.
    assert_eq!(unsafe {{ {prefix}_default_inputs(inputs.as_mut_ptr(), N_P) }}, {p}_SOLVED);
    assert_eq!(Inputs::from_flat(&inputs), Some(Inputs::default()));
    let expected = Solver::new().solve(&Inputs::default());
    let solver = {prefix}_new();
    assert!(!solver.is_null());
    let mut summary = Summary::default();
    // SAFETY: a solver from `_new`, N_P inputs, a summary to write.
    let code = unsafe {{ {prefix}_solve(solver, inputs.as_ptr(), N_P, &mut summary) }};
    match expected {{
        Ok(s) => {{
            assert_eq!(code, {p}_SOLVED);
            assert_eq!(summary.tf, s.tf);
            assert_eq!(summary.nodes, s.nodes);
            assert_eq!(summary.stages, s.objective.len());
            assert_eq!(summary.objective, s.objective[0]);
            let copy = |f: unsafe extern "C" fn(*const Handle, *mut f64, usize) -> usize| {{
                // SAFETY: the solver; first the size, then a buffer of that size.
                let n = unsafe {{ f(solver, std::ptr::null_mut(), 0) }};
                let mut v = vec![0.0; n];
                assert_eq!(unsafe {{ f(solver, v.as_mut_ptr(), n) }}, n);
                v
            }};
            assert_eq!(copy({prefix}_objective), s.objective);
            assert_eq!(copy({prefix}_times), s.t);
            assert_eq!(copy({prefix}_states), s.x);
            assert_eq!(copy({prefix}_controls), s.u);
        }}
        Err(e) => assert_ne!(code, {p}_SOLVED, "Rust: {{e}}"),
    }}
    // SAFETY: from `_new`, freed once.
    unsafe {{ {prefix}_free(solver) }};
}}

#[test]
fn the_header_declares_the_crates_sizes() {{
    let header = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/{prefix}.h"))
        .expect("include/{prefix}.h");
    let define = |name: &str| -> usize {{
        let key = format!("#define {p}_{{name}} ");
        header
            .lines()
            .find_map(|l| l.strip_prefix(key.as_str()))
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or_else(|| panic!("{{key}} in the header"))
    }};
    assert_eq!(define("N_INPUTS"), N_P);
    assert_eq!(define("N_STATES"), {prefix}::N_X);
    assert_eq!(define("N_CONTROLS"), {prefix}::N_U);
    assert_eq!(Inputs::from_flat(&DEFAULT_INPUTS), Some(Inputs::default()));
}}

#[test]
fn bad_calls_and_bad_inputs_are_codes_with_a_message() {{
    let solver = {prefix}_new();
    let mut summary = Summary::default();
    let mut inputs = [0.0; N_P];
    // SAFETY: buffers of the sizes given; null where the ABI allows it.
    unsafe {{
        assert_eq!({prefix}_default_inputs(inputs.as_mut_ptr(), N_P), {p}_SOLVED);
        assert_eq!({prefix}_solve(std::ptr::null_mut(), inputs.as_ptr(), N_P, &mut summary), {p}_BAD_CALL);
        assert_eq!({prefix}_solve(solver, std::ptr::null(), N_P, &mut summary), {p}_BAD_CALL);
        assert_eq!({prefix}_solve(solver, inputs.as_ptr(), N_P + 1, &mut summary), {p}_BAD_CALL);
        let mut message = [0 as std::ffi::c_char; 64];
        let n = {prefix}_last_error(solver, message.as_mut_ptr(), message.len());
        assert!(n > 0, "a message for the wrong count");
        assert_eq!(message[n.min(63)], 0, "NUL-terminated");
        inputs[0] = f64::NAN;
        assert_eq!({prefix}_solve(solver, inputs.as_ptr(), N_P, &mut summary), {p}_INPUT_ERROR);
        let n = {prefix}_last_error(solver, std::ptr::null_mut(), 0);
        assert!(n > 0);
        assert_eq!({prefix}_states(solver, std::ptr::null_mut(), 0), 0, "no solution kept");
        {prefix}_free(solver);
        {prefix}_free(std::ptr::null_mut());
    }}
}}
"##
    )
}

/// The README's section on the C ABI.
fn readme_section(prefix: &str) -> String {
    format!(
        "\n## From C (`--c-api`)\n\n\
         `include/{prefix}.h` declares a C ABI over the solver: `{prefix}_new`, \
         `{prefix}_solve` (the inputs flat in declaration order, SI: the header lists them \
         with their units), a summary (status, tf, nodes, objective), copies of the last \
         solution's objective, node times, states and controls, and the last error's \
         message. No panic crosses the boundary; every pointer is checked for null. \
         `cargo build --release` makes `target/release/lib{prefix}.a` and \
         `lib{prefix}.so`; `c/example.c` is a C program that solves and prints:\n\n\
         ```sh\n\
         cargo build --release\n\
         cc c/example.c -Iinclude target/release/lib{prefix}.a -lm -lpthread -ldl -o example\n\
         ./example\n\
         ```\n\n\
         `tests/c_api.rs` calls the functions as C does and compares them with `Solver::solve`.\n"
    )
}
