//! The registry of diagnostic codes: a title, a long explanation and an example for every code
//! the compiler, the runtime drivers and the parser emit (shown by `descent explain CODE`).
//!
//! Codes by family: E01xx syntax (owned by the `dsl` crate, see `dsl::syntax_codes`), E02xx names
//! and imports, E03xx units and types, E04xx convexity, E05xx model structure, E06xx problem
//! level, E07xx emission (`descent emit`), Wxxxx warnings. A code, once published, keeps its
//! meaning: scripts and editors match on it. New codes go at the end of their family.

pub use dsl::diagnostic::CodeDoc;

/// The documentation of one code, or `None` if no such code exists. Case-insensitive
/// (`e0302` finds `E0302`).
pub fn lookup(code: &str) -> Option<CodeDoc> {
    all().find(|doc| doc.code.eq_ignore_ascii_case(code.trim()))
}

/// Every code in order: the syntax codes of the parser first, then the compiler's.
pub fn all() -> impl Iterator<Item = CodeDoc> {
    dsl::syntax_codes()
        .iter()
        .cloned()
        .chain(COMPILER_CODES.iter().cloned())
}

/// The codes the compiler and the solve drivers emit (everything but E01xx).
pub const COMPILER_CODES: &[CodeDoc] = &[
    // -----------------------------------------------------------------------------------------
    // E02xx names and imports
    CodeDoc {
        code: "E0201",
        title: "name defined twice",
        explanation: "\
Every name in a scope must be unique: constants, bodies, vehicles, models, defs and missions \
share the file scope, and the names of the built-in prelude (`point_mass`, `rigid_body`, `g0`, \
`glide_slope`, `pointing`, `tilt`, `gimbal`) are part of it too. Inside a model, params, states, \
controls, lets and outputs share the model's scope, and a mission sees all of them by name.

A second definition would make every later use ambiguous (is `Lander.alpha` the first vehicle's \
or the second's?), so it is an error rather than a silent shadowing. The diagnostic points at the \
second definition and shows the first one as a secondary label.

Fix: rename one of the two (`Lander_heavy`), or delete the duplicate. To use your own version of \
a prelude function, give it a new name (`my_glide_slope`).",
        example: "\
const g_e = 9.807 m/s^2
const g_e = 9.81 m/s^2        // error: `g_e` is already defined above
",
    },
    CodeDoc {
        code: "E0202",
        title: "unknown name",
        explanation: "\
The name is not a constant, record, model, def, state, control, let, output, input or def \
parameter in scope, nor one of the built-in names `tf`, `t`, `tau`, `up`. Names are \
case-sensitive, and a model's states are in scope only in the mission that binds the model \
with `model NAME(…)` (and inside the model itself).

When a similar name exists, the help line suggests it (`did you mean thrust_max?`).

Fix: correct the spelling, `import` the file that defines the name, or define it (`const`, \
`input`, a field of a `vehicle`).",
        example: "\
vehicle Lander { thrust_max = 13000 N }
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(T) <= thrust_max }   // error: unknown name (the field is `Lander.thrust_max`)
}
",
    },
    CodeDoc {
        code: "E0203",
        title: "unknown field of a record",
        explanation: "\
`A.b` reads field `b` of the `body` or `vehicle` named `A`, and the record has no such field. \
Fields are read exactly as written in the record's block; a field can only refer to fields \
defined before it in the same block.

For vectors, `.x .y .z .w` and combinations like `.xy` are swizzles, not fields: an invalid \
swizzle is E0307.

Fix: correct the field name (the help line lists close matches) or add the field to the record.",
        example: "\
vehicle Lander { dry_mass = 1505 kg }
const m_dry = Lander.drymass     // error: `Lander` has no field `drymass`
",
    },
    CodeDoc {
        code: "E0204",
        title: "file not found or not readable",
        explanation: "\
An `import \"path\"` (or the file named on the command line) could not be read: it does not \
exist, it is a directory, a FIFO or a device (only regular files are read), it is larger than \
4 MiB, or it is not UTF-8 text (the diagnostic points at the first invalid byte). An import must \
also name a `.descent` file (a link is judged by the file it points to): any other file is not \
read at all, so that no diagnostic can show a line of it. Import paths are relative to the file \
that contains the `import`, not to the current directory, and use `/` as separator on every \
platform.

Fix: correct the path (e.g. `\"../lib/mars.descent\"` from a file in a sub-folder) or create \
the file.",
        example: "\
import \"lib/marz.descent\"      // error: no such file beside this one
",
    },
    CodeDoc {
        code: "E0205",
        title: "import cycle",
        explanation: "\
A file imports itself, directly or through other files (`a.descent` imports `b.descent` which \
imports `a.descent`). Imports are read once and in order, so a cycle has no meaning.

Fix: move the shared definitions (bodies, vehicles, constants) into a third file that both \
import, and let it import neither.",
        example: "\
// file a.descent
import \"b.descent\"
// file b.descent
import \"a.descent\"              // error: import cycle a.descent -> b.descent -> a.descent
",
    },
    CodeDoc {
        code: "E0206",
        title: "unknown function",
        explanation: "\
The called name is neither a built-in function (`norm dot cross exp ln sqrt abs sin cos tan \
asin acos atan2 min max diag inv transpose skew rotate dcm omega altitude horizontal initial \
final integral rate`), nor a `def` of this file, of an imported file or of the prelude \
(`glide_slope pointing tilt gimbal`).

Fix: correct the spelling (the help line suggests a close match), import the file that defines \
the `def`, or write the `def`.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { glideslope(r, 4 deg) }   // error: did you mean `glide_slope`?
}
",
    },
    CodeDoc {
        code: "E0207",
        title: "wrong arguments to a call",
        explanation: "\
The call does not match the function's parameters: too many or too few positional arguments, \
a named argument the function does not have, a parameter given twice, a required parameter \
left out, or a positional argument written after a named one. Built-ins take only positional \
arguments; `def`s take positional arguments first, then named ones for the parameters with \
defaults (`glide_slope(r, 12 deg, apex = [900, 0, 150] m)`).

Fix: compare with the definition (`descent prelude` shows the prelude's defs) and pass each \
parameter once.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(T, v) <= 1 N }      // error: `norm` takes 1 argument, 2 given
}
",
    },
    CodeDoc {
        code: "E0208",
        title: "unknown model in a mission",
        explanation: "\
The mission's `model NAME(…)` line names no model of this file, of its imports or of the prelude \
(which provides `point_mass` and `rigid_body`).

Fix: correct the name, or import the file that defines the model.",
        example: "\
mission M {
    model pointmass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)   // error: did you mean `point_mass`?
}
",
    },
    CodeDoc {
        code: "E0209",
        title: "model parameter not bound, or unknown parameter",
        explanation: "\
A mission's `model NAME(p = …)` line must give a value to every `param` of the model that has \
no default, and may name only params the model declares. Params are bound by name only. An \
unbound gravity vector or mass-depletion constant would leave the dynamics undefined.

Fix: add the missing `name = value` (the message says which param), or remove or rename the \
unknown one.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2)   // error: param `alpha` of `point_mass` is not bound
}
",
    },
    CodeDoc {
        code: "E0210",
        title: "`units` comes after an item other than `import`",
        explanation: "\
`units nondimensional` changes how every literal of the file is read, so it must come before \
every item other than `import`s (imports, comments and blank lines may precede it, as in \
LANGUAGE.md §1). It may appear once.

Fix: move the `units` line up, right after the imports.",
        example: "\
const g = 1
units nondimensional      // error: `units` must be the first item
",
    },
    CodeDoc {
        code: "E0211",
        title: "unknown setting key",
        explanation: "\
A settings block has a key it does not know. The keys are:
- `horizon { … }`: `step` (s) or `nodes` (integer), `time` (a duration, `search(a .. b)` or \
`free(guess = …, a .. b)`), `method` (`trapezoid`, `foh`, `zoh`);
- `convexify successive { … }`: `iterations`, `trust_region`, `virtual_control`, `tolerance`;
- `solver { … }`: the Clarabel settings listed in docs/language.md (e.g. `max_iter`, \
`tol_feas`, `tol_gap_abs`, `tol_gap_rel`, `time_limit`);
- `guess { … }`: the names of the model's states and controls, and `tf`;
- `convexify`: the methods `auto`, `lossless`, `successive`.

Fix: correct the key (the help line suggests a close match) or remove it.",
        example: "\
mission M {
    horizon { steps = 1 s   time = 60 s }    // error: unknown key `steps`; did you mean `step`?
}
",
    },
    CodeDoc {
        code: "E0212",
        title: "duplicate statement or setting",
        explanation: "\
A mission may have one `model` line, one `horizon`, one `convexify`, one `solver`, one `guess` \
and one `frame up`, and one objective (further stages are written `then minimize …`); inside a \
settings block each key appears once, and `step` and `nodes` exclude each other. With two of \
them it is unclear which one holds. (Several `subject to`, `initial` and `final` blocks are \
fine: their conditions add up.)

Fix: merge the two into one, or delete one of them.",
        example: "\
mission M {
    horizon { step = 1 s   step = 0.5 s   time = 60 s }   // error: `step` is set twice
}
",
    },
    CodeDoc {
        code: "E0213",
        title: "recursive `def`",
        explanation: "\
A `def` is inlined at every call, so a `def` that calls itself, directly or through another \
`def`, would never finish expanding. The language has no loops or recursion by design: every \
constraint is a fixed expression per node.

Fix: write the expression out, or split it into non-recursive `def`s.",
        example: "\
def climb(x) = climb(x) + 1 m        // error: `climb` calls itself
const h = climb(0 m)
",
    },
    CodeDoc {
        code: "E0214",
        title: "`--set` names no input of the mission",
        explanation: "\
`descent solve --set NAME=VALUE` overrides a mission's `input NAME = …`; the NAME given is not an \
input of the selected mission, or the text is not of the form NAME=VALUE at all. Only inputs can \
be overridden: constants, record fields and model params are compiled into the problem.

Fix: correct the name (or write `--set NAME=VALUE`), or turn the constant into an `input` in the \
mission.",
        example: "\
mission M {
    input r0 = [2000, 0, 1500] m
    // descent solve file.descent --set r_0=[1500,500,2000]m
    //   error: `r_0` is not an input of mission `M` (inputs: r0)
}
",
    },
    CodeDoc {
        code: "E0215",
        title: "mission without `model`, objective or horizon",
        explanation: "\
A mission is an optimal-control problem and needs three things: the dynamics (`model NAME(…)`), \
what to optimize (`minimize …` or `maximize …`) and the time grid (`horizon { … }` with `time` \
and `step` or `nodes`). The message names what is missing.

Fix: add the missing statement. For a pure feasibility problem, `minimize 0` is allowed.",
        example: "\
mission M {                                  // error: mission `M` has no `horizon`
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    minimize fuel
}
",
    },
    CodeDoc {
        code: "E0216",
        title: "unknown frame",
        explanation: "\
`frame up = AXIS` says which axis of the inertial frame points up (altitude); the key must be \
`up` and AXIS one of `x`, `y` or `z` (the default). `altitude(r)`, `horizontal(r)`, `up` and the prelude's `glide_slope` \
and `pointing` follow it. Açıkmeşe & Ploen (2007) put altitude first (`frame up = x`).

Fix: write one of `x`, `y`, `z`.",
        example: "\
mission M {
    frame up = w            // error: `w` is not an axis; expected `x`, `y` or `z`
}
",
    },
    CodeDoc {
        code: "E0217",
        title: "imports or `def` calls nested too deeply",
        explanation: "\
Two chains are limited so that checking can never run out of stack: a chain of imports (a file \
that imports a file that imports a file …) may hold 64 files, and an expression may nest 512 \
levels deep counting through the `def`s it calls (a `def` is inlined where it is called, so a \
`def` calling a `def` calling a `def` … nests its bodies). Consts and records have no such \
limit: they are evaluated in dependency order, whatever order the file writes them in.

Fix: import shared files from one place instead of through a chain; write a long chain of \
`def`s as fewer `def`s, or name intermediate values with `let` in a model.",
        example: "\
def d0(x) = d1(x) + 1 m
def d1(x) = d2(x) + 1 m
// … d2 to d599, each calling the next …
const h = d0(0 m)                  // error: nested more than 512 levels deep
",
    },
    CodeDoc {
        code: "E0218",
        title: "`--mission` selects no mission",
        explanation: "\
`--mission NAME` must name one of the file's missions. `descent emit` writes the crate of one \
mission, so it may leave `--mission` out only when the file holds exactly one; `descent solve` \
without `--mission` solves every mission of the file in turn. The message lists the missions \
of the file (or says that it has none: a file of shared bodies and vehicles is checked, not \
solved).

Fix: give `--mission` with one of the listed names, or use the file that holds the mission.",
        example: "\
// file two.descent holds `mission Fig5 { … }` and `mission Fig6 { … }`
// descent emit two.descent --out q          error: holds 2 missions: say which one
// descent solve two.descent --mission Fig8   error: has no mission `Fig8`
",
    },
    CodeDoc {
        code: "E0219",
        title: "`table` items are not checked (retired: no longer reported)",
        explanation: "\
Versions before the Titan parafoil work read `table` items but did not give them a meaning, and \
reported every table with this error so that a file with one did not solve without it. Tables \
are now checked and callable (docs/language.md §13.1): their rows against the header (E0308), \
their keys in increasing order (E0112), their calls against the argument's unit (E0301). The \
code keeps its meaning for old logs and scripts; nothing reports it any more.

Fix: none needed; a file that reported it now checks its tables.",
        example: "\
table Wind(h: m) -> vec3[m/s] {      // was E0219; now a checked table
    0 m   => [0.3, 1.0, 0]
    200 m => [0.3, 1.0, 0]
}
",
    },
    CodeDoc {
        code: "E0220",
        title: "a closed-loop item names something that is not there",
        explanation: "\
A `simulation` flies one mission (`mission NAME`), a `campaign` repeats one simulation \
(`simulation NAME`) and a `sweep` varies one mission or simulation; each of these lines is \
required and must name an item of that kind in the root file (imported files' missions are not \
checked or run). A dispersion (`disperse { NAME ~ … }`) or a varied parameter (`vary NAME by \
…`) must name an `input` of the simulated mission (`r0`) or a field of a `body` or `vehicle` \
(`Lander.thrust_max`): those are the values a run can change before it solves the guidance.

Fix: name an existing item or value; the note lists the mission's inputs.",
        example: "\
mission Fig7 {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5e-4 s/m)
    input r0 = [2000, 0, 1500] m
    initial { r = r0   v = [100, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to { norm(T) in 4972 N .. 13260 N }
    horizon { step = 1 s   time = search(20 s .. 150 s) }
}
simulation Loop { mission Fig7 }
campaign Dispersed {
    simulation Loop
    disperse { v0 ~ normal(v0, 1 m/s) }   // error: Fig7 has no input `v0`
}
",
    },
    CodeDoc {
        code: "E0221",
        title: "unknown or repeated key in a closed-loop item",
        explanation: "\
The statements of `simulation`, `campaign` and `sweep` items have fixed keys: a simulation's \
settings `step` and `end`; `control pid { rate  preset  kp  ki  kd  anti_windup }`; `replan { \
every }`; the error targets `thrust_scale`, `thrust_noise`, `thrust_pointing`, `nav.r`, `nav.v`, \
`nav.m` (optionally `per step`); the recorded values `fuel`, `landing_error`, \
`touchdown_speed`, `tilt`, `final_time`, `max_tracking_error`, `replans` (or the expressions \
`norm(horizontal(final(r)))` and `norm(final(v))`); a campaign's `runs`, `seed`, \
`fuel_capacity`, `max_miss`. Anything else, or a key given twice, is this error: an ignored \
typo would silently run a different experiment.

Fix: use one of the keys listed in the note (a suggestion is given for a near miss).",
        example: "\
mission Fig7 {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5e-4 s/m)
    input r0 = [2000, 0, 1500] m
    initial { r = r0   v = [100, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to { norm(T) in 4972 N .. 13260 N }
    horizon { step = 1 s   time = search(20 s .. 150 s) }
}
simulation Loop {
    mission Fig7
    control pid { rate = 20 Hz   kq = 0.4 }   // error: unknown pid key `kq`
}
",
    },
    CodeDoc {
        code: "E0222",
        title: "a campaign's command line or directory is refused",
        explanation: "\
`descent campaign` and `descent merge` refuse, before writing anything: a `--shard K/N` that is \
not 1 ≤ K ≤ N; `--jobs 0` or `--runs 0`; an output directory that holds a campaign already \
(use `--resume` to finish it, or another directory); a `--resume` of a directory whose manifest \
differs (another campaign, file, seed, run count or shard); and a merge of directories that are \
not the shards of one campaign (different campaigns, files, seeds or run counts, a shard given \
twice or missing, a shard with runs missing: resume it first).

Fix: as the message says; docs/campaigns.md describes the directory and the merge rules.",
        example: "\
descent campaign missions/closed_loop.descent --campaign LowerThrust --shard 3/2 --out out/
",
    },
    CodeDoc {
        code: "E0223",
        title: "one absolute value for swept targets of different units",
        explanation: "\
`vary r0, v0 by [...]` varies its targets together: each case is applied to every target. A \
case relative to the nominal (`10 %`) is applied to each target's own nominal, so the targets \
may have any units; an absolute value (`200 m`) is one value for all of them, so they must \
share its unit and shape.

Fix: write the cases relative to the nominals (`[-10 %, 10 %]`), or vary the targets on \
separate lines.",
        example: "\
mission Fig7 {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5e-4 s/m)
    input r0 = [2000, 0, 1500] m
    input v0 = [100, 0, -75] m/s
    initial { r = r0   v = v0   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to { norm(T) in 4972 N .. 13260 N }
    horizon { step = 1 s   time = search(20 s .. 150 s) }
}
sweep Together {
    mission Fig7
    vary r0, v0 by [[2000, 0, 1600] m]   // error: r0 is in m, v0 in m/s
}
",
    },
    // -----------------------------------------------------------------------------------------
    // E03xx units and types
    CodeDoc {
        code: "E0301",
        title: "mismatched dimensions",
        explanation: "\
Both sides of `+`, `-`, `=`, `<=`, `>=`, `<`, `>` and all three parts of `e in lo .. hi` (and \
both arguments of `min`/`max`) must have the same physical dimension. Units of the same \
dimension mix freely (`1 km + 20 m` is 1020 m: everything is converted to SI); different \
dimensions never do (`norm(T) <= 13 kg` compares a force with a mass).

The labels show the dimension found on each side in SI base units (`m`, `kg*m/s^2`, …).

Fix: this usually points at a real modelling slip: a thrust bound written in kg instead of N, an \
acceleration compared with a velocity, a missing `/ m` for thrust-to-mass. Correct the unit or \
the expression.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(T) <= 13000 kg }      // error: force (kg*m/s^2) vs mass (kg)
}
",
    },
    CodeDoc {
        code: "E0302",
        title: "bare number where a dimensioned value is needed",
        explanation: "\
A number without a unit is dimensionless. Where the other side of the operation has a dimension, \
the number is almost always a forgotten unit: `altitude(r) >= 50` is 50 what — meters, feet, \
kilometers? The compiler does not guess. Write the unit right after the literal (`50 m`).

Exceptions: a bare `0` (or a vector of zeros) matches any dimension (`final { v = [0, 0, 0] }`), \
numbers in products are fine (`0.3 * engine_thrust`), and a file that starts with \
`units nondimensional` is not dimension-checked at all.

Fix: add the unit after the number.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { altitude(r) >= 50 }        // error: a length is needed: write `50 m`
}
",
    },
    CodeDoc {
        code: "E0303",
        title: "argument of a transcendental function must be dimensionless",
        explanation: "\
`sin cos tan exp ln asin acos` and `atan2` are defined on pure numbers: `sin(3 m)` has no \
meaning, and `exp(t)` depends on whether t is in seconds or minutes. Angles are dimensionless \
(`27 deg` is 0.471 rad), so `cos(cant)` is fine. `atan2(y, x)` takes two values of the same \
dimension and is dimensionless (the ratio).

Fix: divide by a reference quantity (`exp(-t / tau_decay)`, `ln(m / Lander.wet_mass)`), or take \
the angle rather than the length.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { sin(altitude(r)) <= 0.5 }   // error: `sin` of a length (m)
}
",
    },
    CodeDoc {
        code: "E0304",
        title: "unknown unit",
        explanation: "\
The unit in a type annotation (`vec3[furlong]`), a setting or a `--set` value is not one the \
compiler knows. Known units: m km cm mm ft; s ms min h; kg; N kN lbf; Pa kPa bar mbar; J W; Hz; \
rad deg; % — and products, quotients and integer powers of them (`kg*m^2`, `m/s^2`, `m^-1`). \
There are no `g` or `t` units: those names are gravity and time.

Fix: use one of the units above (e.g. `ft` instead of `feet`, `deg` instead of `degree`).",
        example: "\
model m1 {
    state x: scalar[feet]          // error: unknown unit `feet`; did you mean `ft`?
    der x = 0 m/s
}
",
    },
    CodeDoc {
        code: "E0305",
        title: "mismatched shapes",
        explanation: "\
The operands have incompatible shapes. `+ -` and comparisons need equal shapes (a vector and a \
scalar are not added element-wise: write `v + [1, 1, 1] m/s` rather than `v + 1 m/s`; a bare \
`0` compares with anything); `*` multiplies a scalar by anything, a matrix by a vector or a \
matrix of matching size; `/` divides by a scalar only. `mat3 * vec2` and `vec3 + vec2` fail. \
A value also has at most 65536 entries (a `vec65536`, a 256×256 matrix): `diag` of 20,000 \
values, or the product of a long column by a long row, is refused before it is built.

Fix: check the shapes in the labels; select components with a swizzle (`r.xy`, `horizontal(r)`) \
or take a norm where a scalar is meant.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { v <= 90 m/s }              // error: vec3 compared with scalar; use norm(v)
}
",
    },
    CodeDoc {
        code: "E0306",
        title: "wrong argument type for a built-in",
        explanation: "\
The built-in function does not accept a value of this shape: `cross` takes two 3-vectors, \
`dot` two vectors of the same length, `norm` a vector, `rotate(q, v)` and `dcm(q)` a quaternion \
(or vec4) first, `skew` and `omega` a 3-vector, `inv` and `transpose` a matrix, `diag` scalars, \
`altitude` and `horizontal` a 3-vector, `initial`/`final`/`integral`/`rate` an expression of \
the trajectory.

Fix: compare with the table of built-ins in docs/language.md.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(cross(r.xy, v.xy)) <= 1 m^2/s }   // error: `cross` needs 3-vectors
}
",
    },
    CodeDoc {
        code: "E0307",
        title: "invalid swizzle or index out of range",
        explanation: "\
Swizzles `.x .y .z .w` pick components 0, 1, 2, 3 of a vector and combine (`.xy`, `.zx`); the \
component must exist (`.w` needs at least 4 components, e.g. a quaternion, where `.w` is \
component 3 — for a scalar-first quaternion the scalar part is `q[0]`). Indexing `v[i]` is \
zero-based with a constant integer index below the length. A scalar has no components.

Fix: use a component the vector has (`r.z`, `v[2]`), or `altitude(r)` for the up component.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { r[3] >= 0 m }             // error: index 3 out of range for vec3 (0..2)
}
",
    },
    CodeDoc {
        code: "E0308",
        title: "value does not match its declared type",
        explanation: "\
A value is given where a type is declared, and the shape or the dimension differs: a model \
param bound in a mission (`g = 3.71 m/s^2` for `param g: vec3[m/s^2]`), a `der` whose right-hand \
side is not the state's dimension per second (`der v = T` for `state v: vec3[m/s]` is a force, \
not an acceleration — the `/ m` is missing), a `param` default, or an `initial`/`final` \
condition against a state.

Fix: compare with the declaration shown as the secondary label.",
        example: "\
model cart {
    state x: scalar[m]
    state v: scalar[m/s]
    control F: scalar[N]
    der x = v
    der v = F                     // error: expected m/s^2 (m/s per second), found N
}
",
    },
    CodeDoc {
        code: "E0309",
        title: "exponent must be a dimensionless constant integer",
        explanation: "\
`x ^ p` with a dimensioned `x` needs `p` to be a constant integer, so that the dimension of the \
result is known (`r.z ^ 2` is m^2, `T ^ 0.5` would be N^0.5, which is no dimension). The \
exponent itself is always dimensionless. A dimensionless base may have any constant exponent \
(`(m / m0) ^ 1.5`). Note: `sqrt` of a dimensioned value is allowed when every exponent of its \
dimension is even (`sqrt(x*x + y*y)`).

Fix: use an integer exponent, or make the base dimensionless by dividing by a reference.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(T) ^ 1.5 <= 1e6 N }  // error: exponent of a force must be an integer
}
",
    },
    CodeDoc {
        code: "E0310",
        title: "not a constraint",
        explanation: "\
Inside `subject to { … }`, `during … { … }`, `initial { … }` and `final { … }` every statement \
must be a condition: a comparison (`= <= >= < >`), `e in lo .. hi`, `and` of conditions, or a \
call of a `def` that is one (`glide_slope(r, 4 deg)`). A plain value such as `norm(T)` says \
nothing to hold. `or` is not convex and is not allowed in constraints.

Fix: add the bound you meant (`norm(T) <= 13 kN`).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(T) }               // error: expected a comparison, found a value
}
",
    },
    CodeDoc {
        code: "E0311",
        title: "setting has the wrong type or dimension",
        explanation: "\
A setting's value has the wrong kind: `step` is a duration (`1 s`), `nodes` a whole number ≥ 2, \
`time` a duration or `search(a .. b)` / `free(guess = …)`, `method` one of `trapezoid foh zoh`, \
`iterations` a whole number, `trust_region`, `virtual_control` and `tolerance` positive numbers, \
solver tolerances positive numbers and `max_iter` a whole number, each in the range the solver \
accepts. A grid holds at most 100 000 nodes: `nodes = …`, and `step = …` at the longest tf a \
solve may try (`step = 1e-5 s` with `time = search(20 s .. 150 s)` would make 15 million); \
under successive convexification also at most 200 000 states and controls over the nodes.

Fix: write the value with the type and unit the key expects (see the settings tables in \
docs/language.md).",
        example: "\
mission M {
    horizon { step = 1 m   time = 60 s }   // error: `step` is a duration: expected s, found m
}
",
    },
    CodeDoc {
        code: "E0312",
        title: "`inv`/`transpose` of a matrix that is not constant",
        explanation: "\
`inv(M)` and `transpose(M)` are evaluated once, at compile time, so their argument must be a \
constant: a literal, a `const`, a record field or a model param bound to a constant (typically \
an inertia matrix: `inv(J)`). An inverse of a matrix that changes along the trajectory would \
have no convex form.

Fix: compute the matrix from constants, or reformulate (for `dcm(q)`, use `transpose(dcm(q))` \
only through `rotate`).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(inv(diag(r.x, r.y, r.z)) * v) <= 1 s^-1 }   // error: not constant
}
",
    },
    CodeDoc {
        code: "E0313",
        title: "bad `during` window",
        explanation: "\
`during a .. b { … }` restricts constraints to part of the horizon. Each end is either a \
fraction of the horizon in `%` (0 % is the first node, 100 % the last) or a time since the start \
(`s`, `min`, …); the two ends may mix (`0% .. 20 s`). An end in any other unit (`0 m`) is an \
error, as are a % end outside 0 % .. 100 %, a negative time, and a start after the end when both \
ends are of the same kind.

Fix: write the ends in % or in seconds, in increasing order.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to {
        during 60 % .. 20 % { altitude(r) >= 100 m }   // error: the window starts after it ends
    }
}
",
    },
    CodeDoc {
        code: "E0314",
        title: "objective must be a scalar of `final`, `initial`, `integral`, `tf`, outputs",
        explanation: "\
An objective is one number for the whole trajectory. It must be a scalar (`norm(final(r))`, not \
`final(r)`), and every state or control in it must be inside `final(…)`, `initial(…)` or \
`integral(…)` (or come through a scalar output such as `fuel`): `minimize norm(T)` does not say \
at which node, `minimize integral(norm(T))` does.

Fix: wrap the node-wise part in `integral`, `final` or `initial`, or take a norm of a vector.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    minimize norm(T)                    // error: node-wise; write integral(norm(T))
}
",
    },
    CodeDoc {
        code: "E0315",
        title: "expected a constant",
        explanation: "\
The value must be known when the file is checked, before anything is solved, but it depends on \
the trajectory (a state, a control, `t`, `tf`, `tau`, `final(…)`) or, where inputs are not \
allowed, on an input. Constants are needed for `const`s, the fields of `body` and `vehicle` \
blocks, `input` defaults, model param bindings, `during` bounds and every setting (`step`, \
`time`, solver tolerances): they size and fill the cone program once.

Fix: compute the value from literals, constants and record fields only; to refer to the \
trajectory, write a constraint or an `output` in the mission instead.",
        example: "\
const half_time = tf / 2          // error: `tf` is not known outside a mission
",
    },
    CodeDoc {
        code: "E0316",
        title: "a distribution that cannot be drawn",
        explanation: "\
`normal(mean, sd)` needs σ ≥ 0 and `uniform(a, b)` needs a ≤ b (after a relative `%` parameter \
is resolved against the nominal); each takes exactly two arguments, in the unit of what is \
drawn. σ = 0 and a = b are allowed (they draw the nominal). In `errors { … }` the values are \
absolute: `%` has no nominal there. Only `normal` and `uniform` exist.

Fix: give a non-negative standard deviation, or bounds in increasing order.",
        example: "\
mission Fig7 {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5e-4 s/m)
    input r0 = [2000, 0, 1500] m
    initial { r = r0   v = [100, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to { norm(T) in 4972 N .. 13260 N }
    horizon { step = 1 s   time = search(20 s .. 150 s) }
}
simulation Loop {
    mission Fig7
    errors { thrust_noise ~ normal(100 N, -25 N) per step }   // error: σ < 0
}
",
    },
    CodeDoc {
        code: "E0317",
        title: "a closed-loop setting outside its domain",
        explanation: "\
A simulation's `step` and `end`, a controller's `rate` and a re-plan's `every` must be positive; \
the controller may not update more often than the truth is integrated (rate ≤ 1 / step: the \
command is held between updates, and an update inside one truth step would be lost); a \
campaign's `runs` is a whole number ≥ 1 and its `seed` a whole number ≥ 0 (below 2⁵³).

Fix: lower the controller rate or make the truth step smaller; give whole counts.",
        example: "\
mission Fig7 {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5e-4 s/m)
    input r0 = [2000, 0, 1500] m
    initial { r = r0   v = [100, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to { norm(T) in 4972 N .. 13260 N }
    horizon { step = 1 s   time = search(20 s .. 150 s) }
}
simulation Loop {
    mission Fig7
    step = 100 ms
    control pid { rate = 20 Hz }   // error: 20 Hz is above the truth's 10 Hz
}
",
    },
    // -----------------------------------------------------------------------------------------
    // E04xx convexity
    CodeDoc {
        code: "E0401",
        title: "nonconvex constraint under the chosen method",
        explanation: "\
Under `convexify lossless` every constraint except the thrust bounds (which the lossless \
relaxation of Açıkmeşe & Ploen 2007 handles) must already be convex: affine equalities, and \
inequalities `convex <= concave` (a norm at most an affine function, a second-order cone). \
`norm(v) >= 10 m/s` is a nonconvex lower bound. Under `successive`, any smooth constraint is \
linearized about the previous iterate (Szmuk 2018), so this error means the expression is not \
differentiable there (e.g. `abs` on both sides of an equality).

Fix: choose `convexify successive`, or rewrite the constraint in convex form; the label shows the \
part that breaks convexity.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to {
        norm(T) in 4000 N .. 13000 N
        norm(v) >= 10 m/s      // error under lossless: nonconvex lower bound
    }
    horizon { step = 1 s   time = 60 s }
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0402",
        title: "nonconvex objective",
        explanation: "\
A `minimize` objective must be convex and a `maximize` objective concave in the solver's \
variables: `minimize norm(final(r))` is fine, `maximize norm(final(r))` is not (maximizing a \
norm has many local optima). Under `successive` the objective is linearized where it is smooth.

Fix: flip the sense, or reformulate (e.g. `maximize final(m)` instead of a nonlinear function of \
the mass).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    maximize norm(final(v))             // error: concave objective expected, found convex
    subject to {
        norm(T) in 4000 N .. 13000 N
    }
    horizon { step = 1 s   time = 60 s }
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0403",
        title: "nonconvex expression inside a norm or cone",
        explanation: "\
A second-order cone `norm(x) <= t` needs `x` affine in the variables. A product of two \
variables, a `sin` of a state or a norm of a norm in `x` makes the cone nonconvex under \
lossless convexification (which does not linearize).

Fix: use `convexify successive`, or keep the argument of the norm affine (precompute constant \
factors).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to {
        norm(T) in 4000 N .. 13000 N
        norm(r.z * v) <= 1e6 m^2/s   // error under lossless: r.z * v is not affine
    }
    horizon { step = 1 s   time = 60 s }
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0404",
        title: "`integral` in a constraint outside a sum with constant weights",
        explanation: "\
A constraint may use `integral(e)` as a term of a sum with constant weights: \
`integral(norm(T)) <= 300 kN*s`, `2 * integral(a) - integral(b) <= final(c)`. Successive \
convexification discretizes each integral as the trapezoid sum of its integrand's node values \
(times the dilation under free final time, linearized), keeping a convex integrand such as a \
norm as second-order cones. An integral inside a nonlinear function (`norm(integral(v))`, \
`sqrt(integral(e))`), multiplied by something that is not a constant (`tf * integral(e)`), or \
of an integrand holding another `integral` or a `rate` is not expressible that way. (Lossless \
convexification takes no integral constraint at all: E0505.)

Fix: move the constant factors onto the integral, bound the integral itself (`integral(v) in \
lo .. hi` for a vector), or define a state that accumulates the quantity (`der E = norm(T)`) \
and bound it at the final node.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { norm(integral(T)) <= 1e6 N*s }   // error: integral inside a norm
    convexify successive
}
",
    },
    // -----------------------------------------------------------------------------------------
    // E05xx model structure
    CodeDoc {
        code: "E0501",
        title: "state without `der`",
        explanation: "\
Every `state` of a model needs exactly one `der NAME = …` that gives its time derivative: the \
dynamics are the ordinary differential equations `ẋ = f(x, u, t)`. A state without one would be \
a free variable at every node, which is never what a guidance problem means.

Fix: add the `der` equation; if the value is really free at every node, make it a `control`.",
        example: "\
model falling {
    state h: scalar[m]
    state v: scalar[m/s]       // error: state `v` has no `der`
    der h = v
}
",
    },
    CodeDoc {
        code: "E0502",
        title: "state with two `der`s",
        explanation: "\
A state has exactly one time derivative. Two `der` equations for the same state are either a \
duplicate or a slip in the state name.

Fix: delete one, or correct the name of the state in the second one.",
        example: "\
model falling {
    state h: scalar[m]
    state v: scalar[m/s]
    der h = v
    der h = -v                 // error: second `der` for `h`
    der v = -3.71 m/s^2
}
",
    },
    CodeDoc {
        code: "E0503",
        title: "`der` of something that is not a state",
        explanation: "\
`der NAME = …` must name a `state` of the same model. Params are constants, controls are chosen \
by the optimizer at each node, lets and outputs are defined by their expression: none of them \
has a derivative of its own.

Fix: declare NAME as a `state` (with its type and unit) or correct the name.",
        example: "\
model cart {
    state x: scalar[m]
    control u: scalar[m/s]
    der x = u
    der u = 0 m/s^2              // error: `u` is a control, not a state
}
",
    },
    CodeDoc {
        code: "E0504",
        title: "`convexify lossless` does not apply: not a point mass with mass depletion",
        explanation: "\
Lossless convexification (Açıkmeşe & Ploen 2007; Blackmore et al. 2010) is exact only for the \
3-DoF point-mass shape: states r (vec3, length), v (vec3, velocity), m (scalar, mass); one \
thrust control T (vec3, force); `der r = v`, `der v = T / m + g` with constant g, `der m = \
-alpha * norm(T)` with constant alpha ≥ 0 (names are free, the structure is recognized). The \
message says which part differs (e.g. a drag term, a quaternion state, a thrust that enters \
`der r`).

Fix: use `convexify successive` (any smooth model), or `convexify auto`, which picks lossless \
when it applies.",
        example: "\
model with_drag {
    param g: vec3[m/s^2]
    param alpha: scalar[s/m]
    state r: vec3[m]
    state v: vec3[m/s]
    state m: scalar[kg]
    control T: vec3[N]
    der r = v
    der v = T / m + g - 0.01 m^-1 * norm(v) * v   // drag: not the point-mass shape
    der m = -alpha * norm(T)
}
mission Drag {
    model with_drag(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    maximize final(m)
    subject to { norm(T) in 4000 N .. 13000 N }
    horizon { nodes = 40   time = 60 s }
    convexify lossless                             // error E0504
}
",
    },
    CodeDoc {
        code: "E0505",
        title: "`convexify lossless` does not apply: a constraint has no lossless form",
        explanation: "\
Lossless convexification changes variables to u = T/m, σ ≥ ‖u‖ and z = ln m (Açıkmeşe & Ploen \
2007, Eqs. 17–19). Constraints on position, velocity and mass carry over, and so do thrust \
bounds `norm(T) in ρ1 .. ρ2` (Eq. 34–36, via the Taylor bounds on exp(-z)) and pointing \
constraints on the thrust direction. A constraint that mixes the thrust vector with other terms \
nonlinearly (`dot(T, v) <= …`, a bound on one thrust component in newtons) has no exact form in \
(u, σ, z).

Fix: use `convexify successive`, or restate the constraint on the thrust direction or the \
thrust magnitude.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to {
        norm(T) in 4000 N .. 13000 N
        dot(T, v) <= 0 N*m/s   // error under lossless: no form in u, sigma, z
    }
    horizon { step = 1 s   time = 60 s }
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0506",
        title: "`time = free(…)` under `convexify lossless`",
        explanation: "\
`time = free(guess = …)` makes tf a decision variable through time dilation inside successive \
convexification (Szmuk 2018), so it needs `convexify successive` (or `auto`, which then \
resolves to successive). Lossless convexification has no dilation: it solves at fixed tf.

`time = search(a .. b)` works with both methods: a golden-section search on tf around \
fixed-time solves, lossless (Blackmore et al. 2010 show the fuel is unimodal in tf) or \
successive (one SCvx solve per tf, as Mazouz 2019 runs G-COLD), and a fixed `time = 60 s` \
works with both too.

Fix: write `convexify successive`, or under lossless search tf with `time = search(a .. b)`.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    horizon { nodes = 40   time = free(guess = 60 s) }   // error: `free` needs successive
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0507",
        title: "model without states or controls",
        explanation: "\
A model is the dynamics of an optimal-control problem: states that evolve by their `der` \
equations and controls chosen at every node. A model with neither (only params, lets or \
outputs) leaves a mission nothing to decide and nothing to integrate, so no cone program can \
be built for it.

Fix: declare the states with their `der` equations and the controls, or use the prelude's \
`point_mass` or `rigid_body`.",
        example: "\
model empty {                   // error: no states and no controls
    param k: scalar = 1
}
",
    },
    // -----------------------------------------------------------------------------------------
    // E06xx problem level
    CodeDoc {
        code: "E0601",
        title: "infeasible",
        explanation: "\
The solver proved that no trajectory satisfies all constraints at once. Under lossless \
convexification the proof is made on an outer approximation of the thrust bounds (a problem that \
contains the mission's), at every tf tried, and its certificate is checked without trusting the \
solver; when that is not possible the error is E0605 instead. Under successive \
convexification it is proven only where the subproblem without virtual control is the \
mission's own problem (affine dynamics, fixed tf, every constraint convex), after the loop \
did not converge, and, for any model, when a constraint is violated at t = 0 and reads there \
only the inputs and states that `initial` fixes (no control, no `tf`): its value is known \
before solving (e.g. an angle-of-attack bound that the initial velocity already breaks). \
Elsewhere a mission without a solution ends `failed`, `max_iterations` or `inaccurate` with \
E0606. The diagnostic names the \
constraints involved (by span and node range) from the infeasibility certificate. \
Typical causes in powered descent: the initial state is too far or too fast for the thrust and \
fuel available (the divert is beyond the vehicle's reach), tf is too short, a glide slope that \
the initial position already violates, or a terrain constraint that cuts off the landing site.

Fix: check the named constraints first; widen the time window (`time = search(…)`), relax the \
bound, or start from a feasible initial state. `descent solve --json` reports the same.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    subject to { norm(T) in 10 N .. 100 N }   // far too little thrust to stop: infeasible
    minimize fuel
    horizon { step = 1 s   time = 20 s }
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0602",
        title: "unbounded (not reported: the programs are bounded)",
        explanation: "\
\
An objective that can be made arbitrarily good. This version does not report it, because none \
of the programs it solves can be unbounded: lossless convexification requires the thrust bounds \
`norm(T) in ρ1 .. ρ2`, which with the dynamics bound every variable of its cone program, and \
each successive-convexification subproblem penalizes its step from the reference (the trust \
region), so its objective is bounded below. A mission whose objective has no bound — `minimize \
final(r).x` with a free final position and no thrust limit — shows as W0602 instead: the loop \
keeps improving the objective by a step that does not shrink. The code is kept so that older \
reports and scripts still resolve it.

Fix: add the missing bound (thrust limits, a final condition, a bound on tf).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, 0] m/s   m = 1905 kg }
    minimize final(r).x                 // nothing bounds the final x: W0602, the step does not shrink
    horizon { step = 1 s   time = 30 s }
    convexify successive
}
",
    },
    CodeDoc {
        code: "E0603",
        title: "numerical failure or iteration limit",
        explanation: "\
The interior-point solver (Clarabel) stopped without a certificate: it hit `max_iter`, the \
`time_limit`, or lost accuracy (status `inaccurate`, `max_iterations` or `failed` in the JSON \
result). Usual causes are poor scaling (values spanning many orders of magnitude, e.g. meters \
and megagrams with a huge `virtual_control` weight) or a problem on the edge of feasibility.

Fix: raise `solver { max_iter = 400 }`, loosen the tolerances, use a coarser grid, or rescale \
(km and tonnes, or `units nondimensional` with scaled quantities).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to {
        norm(T) in 4000 N .. 13000 N
    }
    horizon { step = 1 s   time = 60 s }
    convexify lossless
    solver { max_iter = 5 }      // far too few iterations: status max_iterations
}
",
    },
    CodeDoc {
        code: "E0604",
        title: "time-of-flight search found no feasible tf (now E0601 or E0605)",
        explanation: "\
\
`time = search(a .. b)` solves the problem at several times of flight in [a, b]. When none of \
them has a solution, this version says what it established: E0601 (infeasible) when every tf \
tried was proven infeasible, with the tf values tried in the label; E0605 or E0603 when some tf \
could not be decided. Either the bracket does not contain a feasible tf (a too short: not \
enough time to stop; b too long: not enough fuel to hover that long), or the problem is \
infeasible for every tf. E0604 itself is left for a bracket the search cannot use (not finite \
after the necessary conditions narrowed it), which the check's own E0311 on `a < b` makes \
unreachable from a file.

Fix: widen the bracket, or fix tf to one value and read the diagnostic it gives.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to {
        norm(T) in 4000 N .. 13000 N
    }
    horizon { step = 1 s   time = search(2 s .. 5 s) }   // no tf in 2..5 s lands: E0601
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0605",
        title: "lossless convexification found no solution and cannot prove there is none",
        explanation: "\
Lossless convexification (Açıkmeşe & Ploen 2007) solves a convex *restriction* of the thrust \
bounds ρ1 ≤ ‖T‖ ≤ ρ2 in the variables z = ln m: the upper bound ρ2 e^(−z) is replaced by a tangent \
below it (and, where the exact exponential cone is not used, the lower bound by a quadratic above \
it). When that restriction has no solution, `descent` solves an *outer* approximation (the secant \
of ρ2 e^(−z) over the mass band, a problem that contains the mission's) and moves the tangent onto \
its mass profile. If the outer problem has a solution but the restriction still has none, nothing \
is proven: the mission may or may not be flyable at this tf, and `infeasible` would be a guess. \
Status `failed`, exit 3; the relaxed solution, if any, is in the report.

Fix: under `convexify auto` this falls back to successive convexification, which works on the \
nonconvex bounds directly (W0603); or write `convexify successive`; or change tf.",
        example: "\
mission Budget {
    frame up = x
    model point_mass(g = [-3.7114, 0, 0] m/s^2, alpha = 1 / (225 s * 9.807 m/s^2 * cos(27 deg)))
    initial { r = [1500, 0, 2000] m   v = [-75, 0, 100] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s   m >= 1506.8804 kg }   // 0.01 kg above the relaxation's best
    minimize fuel
    subject to {
        norm(T) in 5580 N * cos(27 deg) .. 14880 N * cos(27 deg)
        glide_slope(r, 4 deg)
    }
    horizon { step = 1 s   time = 78 s }
    convexify lossless
}
",
    },
    CodeDoc {
        code: "E0606",
        title: "the solution violates the mission's constraints at some nodes",
        explanation: "\
`descent` evaluates every constraint of the mission at every node of the solution, from the \
mission's own expressions and independently of the method's program, and propagates the \
model's own `der` equations: a violation beyond 1e-6 of the constraint's magnitude, or a \
dynamics residual above 1e-3, makes the solution `inaccurate` (exit 3). The diagnostic names \
each violated constraint by its span with its nodes, the time and the size of the violation \
in the constraint's units and relative to its magnitude (`--json`: the nodes in the \
warning's `nodes`).

Under successive convexification every nonconvex constraint is linearized about the \
reference with a penalized buffer, and the loop stops on the virtual control and the step: a \
loop that converges with a buffer above zero has found a stationary point of the penalized \
problem that violates the constraint (Mao, Szmuk & Açıkmeşe 2016). Often the constraints \
leave no trajectory near it (a conflict the linearization cannot prove); a constraint that is \
violated already at t = 0 by the fixed initial state is E0601 instead. Fix: loosen the named \
constraint, or start elsewhere (`guess { … }`).

Lossless convexification replaces ρ1 ≤ ‖T‖ by ‖T/m‖ ≤ σ with the bounds on σ; the theory says \
‖T/m‖ = σ at the optimum, but not always (an objective that does not reward less fuel, such as \
`minimize 0` or `maximize fuel`; a vertical descent from rest, above all with a pointing \
constraint, Açıkmeşe, Carson & Blackmore 2013). Where the relaxation is loose the thrust can fall \
below its minimum and the fuel burnt is σ's, not ‖T‖'s. The checks read the physical \
trajectory (thrust T = u·m, mass e^z), and the diagnostic names the loose nodes too (what W0601 \
reported when nothing is violated). Fix: `convexify auto` recovers by successive convexification started from this solution (W0603); \
or write `convexify successive`; or give the objective a reason to be tight (minimum fuel).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize 0                                   // any trajectory is optimal: ‖T‖ may fall below ρ1
    subject to { norm(T) in 4000 N .. 50000 N }  // error: violated at some nodes
    horizon { step = 1 s   time = 60 s }
    convexify lossless
}
",
    },
    // -----------------------------------------------------------------------------------------
    // E07xx emission
    CodeDoc {
        code: "E0701",
        title: "the mission cannot be emitted as a solver crate",
        explanation: "\
`descent emit` writes a standalone Rust crate that solves the mission at run time from its \
inputs, and must give the answer `descent solve` gives at any inputs. A mission the emitter \
cannot reproduce exactly is refused with this error and nothing is written: a mission solved by \
successive convexification with `time = search(…)` on a `nodes = N` grid and a path constraint \
whose window is given in seconds (its nodes move with tf at the one node count, and an emitted \
crate keeps one subproblem structure for it, which each tf restarts: on a `step` grid each tf \
has its own node count and structure, and such a search is emitted; the error points at that \
constraint), or whose formulation folds an \
input's value into a coefficient at compile time (e.g. `k * norm(T) <= 5 N` with `k` an input; the error points at \
that constraint), or a lossless mission whose constraint or objective uses `integral` or `rate` \
(not written as straight-line Rust for the lossless engine; the error points at the constraint \
and the note names the construct). docs/emit.md says what an emitted crate holds.

Fix: solve the mission in process (`descent solve`, or `compiler::solve` from Rust), search tf \
on a `step` grid, give the window in percent of the horizon (`during 0% .. 10%`), fix the \
time of flight (`time = free(guess = …)` lets successive convexification choose it), or write \
the constraint without the construct.",
        example: "\
mission Hover {
    …
    subject to {
        during 0 s .. 5 s {
            norm(T) <= 8000 N                    // error: its nodes move with tf
        }
    }
    horizon {
        nodes = 20
        time = search(30 s .. 50 s)
    }
    convexify successive
}
",
    },
    // -----------------------------------------------------------------------------------------
    // Warnings
    CodeDoc {
        code: "W0101",
        title: "`<` and `>` mean `<=` and `>=` on a discretized problem",
        explanation: "\
A convex solver works on closed sets, and constraints hold only at the discretization nodes, so \
a strict inequality is indistinguishable from a non-strict one: `altitude(r) > 0 m` is solved as \
`altitude(r) >= 0 m`. The warning makes sure this is not a surprise.

Fix: write `<=` or `>=`; if a margin is needed, add it explicitly (`altitude(r) >= 1 m`).",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    subject to { altitude(r) > 0 m }      // warning: solved as `>=`
}
",
    },
    CodeDoc {
        code: "W0201",
        title: "unused `def` or `const`",
        explanation: "\
A `def` or `const` of the root file is never used by any mission, record or other definition. It \
is often a leftover of an edit, or a constraint the author meant to add to `subject to` and \
forgot. Definitions in imported files are not reported (libraries define more than each mission \
uses).

Fix: use it, or delete it.",
        example: "\
const margin = 50 m          // warning: `margin` is never used
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    horizon { step = 1 s   time = 60 s }
}
",
    },
    CodeDoc {
        code: "W0202",
        title: "`simulation`, `campaign` and `sweep` items were not checked (no longer reported)",
        explanation: "\
Earlier versions read the closed-loop items of LANGUAGE.md §7 without checking or running them \
and said so with this warning. They are now checked (E0220, E0221, E0316, E0317 and the unit \
codes) and run by `descent simulate`, `descent campaign` and `descent sweep`. The code is kept \
so that older reports and scripts still resolve it.

Fix: nothing to do.",
        example: "\
simulation Loop {                    // was: not checked or run by this version
    mission Fig7
    step = 10 ms
}
",
    },
    CodeDoc {
        code: "W0601",
        title: "lossless relaxation not tight at some nodes (now part of E0606)",
        explanation: "\
Lossless convexification replaces the nonconvex thrust bound ρ1 ≤ ‖T‖ by σ ≥ ‖u‖ with the bounds \
on σ (Açıkmeşe & Ploen 2007, Eq. 19); the theory says the optimum has ‖u‖ = σ at every node. \
Where ‖u‖ < σ the thrust may be below its minimum and the mass follows −α σ m instead of the \
model's −α ‖T‖, so the solution is not a trajectory of the mission. This used to be a warning \
beside status `optimal`; it is now reported as part of error E0606 (status `inaccurate`, exit \
3), which names the loose nodes, the constraints violated there and by how much. The code is \
kept so that older reports and scripts still resolve it.

Fix: see E0606.",
        example: "\
// descent solve fig10.descent --mission Fig10
// error[E0606]: the lossless solution of mission `Fig10` violates 1 constraint(s) and the
//   model's dynamics at 1 node(s): not optimal (status inaccurate)
",
    },
    CodeDoc {
        code: "W0602",
        title: "successive convexification stopped before converging",
        explanation: "\
The successive convexification loop (Szmuk 2018; Mao, Szmuk & Açıkmeşe 2016) hit its \
`iterations` limit while the virtual control or the trust-region step was still above \
`tolerance`. The result may violate the dynamics: the JSON result reports `max_violation`.

Fix: raise `iterations`, give a better `guess { … }`, adjust `trust_region` or \
`virtual_control`, or loosen `tolerance`.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to { norm(T) in 4000 N .. 13000 N }
    horizon { nodes = 30   time = 60 s }
    convexify successive { iterations = 3 }   // warning: stopped after 3 iterations
}
",
    },
    CodeDoc {
        code: "W0603",
        title: "`convexify auto` fell back to successive convexification",
        explanation: "\
Under `convexify auto` a point-mass mission is first solved by lossless convexification. When \
that gives no answer — a solution that violates the mission's constraints at the nodes (E0606), \
no solution without a proof that none exists (E0605), or a solver failure (E0603) — the mission \
is solved by successive convexification instead: from the lossless solution as its initial \
reference when there is one (at that solution's tf), else from the default reference (a \
`search(a .. b)` tf becomes free time in [a, b]). The warning gives the lossless reason; the \
status and numbers are successive convexification's. A proven infeasibility (E0601) is never \
retried.

Fix: nothing, if the successive result is what you want; write `convexify successive` to skip \
the lossless attempt.",
        example: "\
mission M {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [0, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    maximize fuel          // lossless is loose here: recovered by successive convexification
    subject to { norm(T) in 4000 N .. 50000 N }
    horizon { step = 1 s   time = 60 s }
    convexify auto
}
",
    },
];

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;
    use std::path::Path;

    /// The code table of the shared plan (CODES.md), every family.
    const PLANNED: &[&str] = &[
        "E0101", "E0102", "E0103", "E0104", "E0105", "E0106", "E0107", "E0108", "E0201", "E0202",
        "E0203", "E0204", "E0205", "E0206", "E0207", "E0208", "E0209", "E0210", "E0211", "E0212",
        "E0213", "E0214", "E0215", "E0216", "E0217", "E0218", "E0219", "E0220", "E0221", "E0222",
        "E0301", "E0302", "E0303", "E0304", "E0305", "E0306", "E0307", "E0308", "E0309", "E0310",
        "E0311", "E0312", "E0313", "E0314", "E0315", "E0316", "E0317", "E0401", "E0402", "E0403",
        "E0501", "E0502", "E0503", "E0504", "E0505", "E0506", "E0507", "E0601", "E0602", "E0603",
        "E0604", "E0605", "E0606", "W0101", "W0201", "W0202", "W0601", "W0602", "W0603",
    ];

    #[test]
    fn every_planned_code_is_documented() {
        for code in PLANNED {
            let doc = lookup(code).unwrap_or_else(|| panic!("{code} missing from the registry"));
            assert!(!doc.title.is_empty(), "{code}: empty title");
            assert!(doc.explanation.len() > 80, "{code}: explanation too short");
            assert!(!doc.example.trim().is_empty(), "{code}: empty example");
        }
    }

    #[test]
    fn codes_are_unique_well_formed_and_in_family_order() {
        let codes: Vec<&str> = all().map(|d| d.code).collect();
        let unique: BTreeSet<&str> = codes.iter().copied().collect();
        assert_eq!(unique.len(), codes.len(), "duplicate codes in the registry");
        for code in &codes {
            let digits = &code[1..];
            assert!(
                (code.starts_with('E') || code.starts_with('W'))
                    && digits.len() == 4
                    && digits.chars().all(|c| c.is_ascii_digit()),
                "malformed code {code}"
            );
        }
        let compiler: Vec<&str> = COMPILER_CODES.iter().map(|d| d.code).collect();
        let mut sorted = compiler.clone();
        sorted.sort();
        assert_eq!(compiler, sorted, "compiler codes out of order");
        assert!(compiler.iter().all(|c| !c.starts_with("E01")));
    }

    /// docs/diagnostics.md as generated from the registry.
    fn diagnostics_markdown() -> String {
        let mut out = String::from(
            "# Diagnostic codes\n\n\
             Generated from the registry (`compiler/src/codes.rs`, syntax codes from \
             `dsl::syntax_codes`) by\n`DESCENT_BLESS=1 cargo test -p descent --lib codes`; \
             do not edit by hand. `descent explain CODE`\nprints the long explanation of a \
             code with an example.\n",
        );
        let families = [
            ("E01", "Syntax"),
            ("E02", "Names and imports"),
            ("E03", "Units and types"),
            ("E04", "Convexity"),
            ("E05", "Model structure"),
            ("E06", "Problem level"),
            ("E07", "Emission"),
            ("W", "Warnings"),
        ];
        for (prefix, family) in families {
            out.push_str(&format!("\n## {family}\n\n| code | meaning |\n|---|---|\n"));
            for doc in all().filter(|d| d.code.starts_with(prefix)) {
                out.push_str(&format!(
                    "| {} | {} |\n",
                    doc.code,
                    doc.title.replace('|', "\\|")
                ));
            }
        }
        out
    }

    #[test]
    fn docs_diagnostics_md_lists_every_code() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/diagnostics.md");
        let expected = diagnostics_markdown();
        if std::env::var_os("DESCENT_BLESS").is_some_and(|v| v != "0") {
            std::fs::write(&path, &expected).expect("write docs/diagnostics.md");
        }
        let actual = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            actual == expected,
            "docs/diagnostics.md is out of date: run DESCENT_BLESS=1 cargo test -p descent --lib codes"
        );
    }

    #[test]
    fn lookup_is_case_insensitive_and_rejects_unknown_codes() {
        assert_eq!(lookup("e0302").map(|d| d.code), Some("E0302"));
        assert_eq!(lookup(" W0101 ").map(|d| d.code), Some("W0101"));
        assert!(lookup("E9999").is_none());
        assert!(lookup("").is_none());
    }

    /// Every `"E0…"`/`"W0…"` string literal in the sources of the workspace's crates.
    fn codes_used_in_sources() -> BTreeSet<(String, String)> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut found = BTreeSet::new();
        for krate in ["dsl", "compiler", "runtime"] {
            let mut stack = vec![root.join(krate).join("src")];
            while let Some(dir) = stack.pop() {
                let Ok(entries) = std::fs::read_dir(&dir) else {
                    continue;
                };
                for entry in entries.flatten() {
                    let path = entry.path();
                    if path.is_dir() {
                        stack.push(path);
                    } else if path.extension().is_some_and(|e| e == "rs")
                        && !path.ends_with("codes.rs")
                    {
                        let text = std::fs::read_to_string(&path).unwrap_or_default();
                        for code in code_literals(&text) {
                            found.insert((code, path.display().to_string()));
                        }
                    }
                }
            }
        }
        found
    }

    /// String literals of the form `"E0123"` or `"W0123"` in a Rust source text.
    fn code_literals(text: &str) -> Vec<String> {
        let bytes = text.as_bytes();
        let mut out = Vec::new();
        for i in 0..bytes.len().saturating_sub(6) {
            let window = &bytes[i..i + 7];
            if window[0] == b'"'
                && (window[1] == b'E' || window[1] == b'W')
                && window[2..6].iter().all(u8::is_ascii_digit)
                && window[6] == b'"'
            {
                out.push(String::from_utf8_lossy(&window[1..6]).into_owned());
            }
        }
        out
    }

    #[test]
    fn literal_scanner_finds_codes_only_in_quotes() {
        let text = r#"Diagnostic::error("E0302", "x"); let s = "W0101"; // E0201 "E03" "E12345""#;
        assert_eq!(code_literals(text), vec!["E0302", "W0101"]);
    }

    #[test]
    fn every_code_used_in_the_sources_is_in_the_registry() {
        let missing: Vec<String> = codes_used_in_sources()
            .into_iter()
            .filter(|(code, _)| lookup(code).is_none())
            .map(|(code, file)| format!("{code} (used in {file})"))
            .collect();
        assert!(missing.is_empty(), "undocumented codes: {missing:?}");
    }
}

#[cfg(test)]
mod example_tests {
    use super::*;

    /// Codes whose example needs more than one file, the command line, a solve, or a chain
    /// too long to print (E0217: tests/ui/names/def_chain_too_deep.descent).
    /// E0219 is retired (tables are checked): its example is a valid table.
    const NOT_CHECKABLE: &[&str] = &[
        "E0204", "E0205", "E0214", "E0217", "E0218", "E0219", "E0222",
    ];

    /// The syntax-family codes the checker reports (E0112) give their code on their example.
    #[test]
    fn checked_syntax_examples_trigger_their_code() {
        for code in dsl::CHECKED_SYNTAX_CODES {
            let doc = lookup(code).unwrap_or_else(|| panic!("{code} undocumented"));
            let result = crate::check::check_source("example.descent", doc.example);
            let codes: Vec<&str> = result.diagnostics.iter().map(|d| d.code).collect();
            assert!(codes.contains(code), "{code}: example gives {codes:?}");
        }
    }

    /// What `descent check` and then `descent solve` report for the first mission of
    /// `example`: the check's diagnostics with the pre-solve analysis, and when those have no
    /// error, the solve's.
    fn check_then_solve(example: &str) -> Vec<&'static str> {
        let mut result = crate::check::check_source("example.descent", example);
        crate::check::analyze(&mut result);
        let mut codes: Vec<&str> = result.diagnostics.iter().map(|d| d.code).collect();
        if let Some(mission) = result.program.as_ref().and_then(|p| p.missions.first()) {
            let inputs: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
            let solved = match crate::solve_ir(mission, &inputs, &Default::default()) {
                Ok(s) => s.diagnostics,
                Err(e) => e.diagnostics(),
            };
            codes.extend(solved.iter().map(|d| d.code));
        }
        codes
    }

    /// The example of every convexity, structure and problem-level code (E04xx–E06xx, W06xx)
    /// produces that code through `check` or `solve`, as `descent explain` promises. W0601 is
    /// retired (part of E0606): its example is the message it used to print; E0602 and E0604
    /// are not reported, and their examples show what is reported instead.
    #[test]
    fn solve_time_examples_trigger_their_code() {
        let mut wrong = Vec::new();
        for doc in COMPILER_CODES {
            let family = ["E04", "E05", "E06", "W06"]
                .iter()
                .any(|f| doc.code.starts_with(f));
            if !family || doc.code == "W0601" {
                continue;
            }
            // Retired codes: their example shows what is reported instead.
            let expected = match doc.code {
                "E0602" => "W0602",
                "E0604" => "E0601",
                code => code,
            };
            let codes = check_then_solve(doc.example);
            if !codes.contains(&expected) {
                wrong.push(format!("{}: example gives {codes:?}", doc.code));
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    }

    /// The example of every code the checker can report produces that code when checked.
    #[test]
    fn examples_trigger_their_code() {
        let mut wrong = Vec::new();
        for doc in COMPILER_CODES {
            let family_checked = doc.code.starts_with("E02")
                || doc.code.starts_with("E03")
                || matches!(
                    doc.code,
                    "E0404" | "E0501" | "E0502" | "E0503" | "E0507" | "W0101" | "W0201"
                );
            if !family_checked || NOT_CHECKABLE.contains(&doc.code) {
                continue;
            }
            let result = crate::check::check_source("example.descent", doc.example);
            let codes: Vec<&str> = result.diagnostics.iter().map(|d| d.code).collect();
            if !codes.contains(&doc.code) {
                wrong.push(format!("{}: example gives {codes:?}", doc.code));
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    }
}
