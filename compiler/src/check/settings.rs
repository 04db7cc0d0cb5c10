//! Setting blocks: `horizon`, `convexify`, `solver`.
//!
//! Every value is a constant. Unknown keys are E0211 (with "did you mean"), a key given twice is
//! E0212, a value of the wrong type or dimension is E0311. Solver keys and their ranges are
//! `runtime::Settings`'s (Clarabel 0.11's `DefaultSettings` field names): one list, read here
//! once, so that `solve` never refuses a key `check` accepted.

use dsl::ast::{self, ExprKind};
use dsl::{Diagnostic, Span};

use crate::ir::{self, Dim, Discretization, Grid, Shape, SuccessiveSettings, TimeOfFlight};

use runtime::SettingKind;

use super::{suggest, Checker, Cx};

const TIME: Dim = Dim {
    length: 0,
    mass: 0,
    time: 1,
};

/// Most nodes of a grid: `horizon { nodes = … }`, or `step = …` at the longest tf.
const MAX_NODES: usize = 100_000;

pub(super) const HORIZON_KEYS: &[&str] = &["step", "nodes", "time", "method"];
pub(super) const SUCCESSIVE_KEYS: &[&str] =
    &["iterations", "trust_region", "virtual_control", "tolerance"];
const METHODS: &[&str] = &["trapezoid", "foh", "zoh"];
const CONVEXIFY: &[&str] = &["lossless", "successive", "auto"];

/// "did you mean" for a setting key: the closest key by edit distance ([`suggest`]), else the
/// key that is a prefix of `name` or has `name` as a prefix, the shorter of the two at least 3
/// characters long (`max_iterations` → `max_iter`), closest in length first.
pub(crate) fn suggest_key<'a>(
    name: &str,
    known: impl IntoIterator<Item = &'a str> + Clone,
) -> Option<&'a str> {
    if let Some(s) = suggest(name, known.clone()) {
        return Some(s);
    }
    known
        .into_iter()
        .filter(|k| {
            let (short, long) = if k.len() <= name.len() {
                (*k, name)
            } else {
                (name, *k)
            };
            short.len() >= 3 && short != long && long.starts_with(short)
        })
        .min_by_key(|k| (k.len().abs_diff(name.len()), *k))
}

impl Checker<'_> {
    fn unknown_key(&mut self, block: &str, key: &ast::Ident, known: &[&str]) {
        let mut d = Diagnostic::error(
            "E0211",
            format!("unknown `{block}` setting `{}`", key.name),
            key.span,
        )
        .with_label("unknown key");
        if let Some(s) = suggest_key(&key.name, known.iter().copied()) {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        self.err(d.with_note(format!("keys: {}", known.join(", "))));
    }

    fn bad_setting(&mut self, key: &str, want: &str, span: Span, found: String) -> Option<f64> {
        let d =
            Diagnostic::error("E0311", format!("`{key}` must be {want}"), span).with_label(found);
        self.err(d);
        None
    }

    /// A positive scalar setting of dimension `dim` (`None`: dimensionless).
    fn setting_number(
        &mut self,
        file: usize,
        key: &str,
        e: &ast::Expr,
        dim: Dim,
        want: &str,
    ) -> Option<f64> {
        let (t, v) = self.const_value(&Cx::constant(file), e)?;
        if t.shape != Shape::Scalar {
            return self.bad_setting(
                key,
                want,
                e.span,
                format!("this is {}", super::shape_name(t.shape)),
            );
        }
        let x = t.data[0];
        let dim_ok = v.dim == dim || !self.dims_on || (x == 0.0 && v.bare);
        if !dim_ok {
            let found = if v.bare {
                "a bare number".to_string()
            } else {
                format!("this is `{}`", v.dim)
            };
            return self.bad_setting(key, want, e.span, found);
        }
        if x <= 0.0 || !x.is_finite() {
            return self.bad_setting(key, want, e.span, format!("this is {x}"));
        }
        Some(x)
    }

    fn setting_int(&mut self, file: usize, key: &str, e: &ast::Expr, min: f64) -> Option<usize> {
        let want = format!("an integer ≥ {min}");
        let x = self.setting_number(file, key, e, Dim::NONE, &want)?;
        if x.fract() != 0.0 || x < min || x > 1e9 {
            self.bad_setting(key, &want, e.span, format!("this is {x}"));
            return None;
        }
        Some(x as usize)
    }

    fn range(&mut self, file: usize, key: &str, e: &ast::Expr) -> Option<(f64, f64)> {
        let ExprKind::Range { lo, hi } = &e.kind else {
            self.bad_setting(
                key,
                "a range `a .. b` of times",
                e.span,
                "not a range".into(),
            );
            return None;
        };
        let a = self.setting_number(file, key, lo, TIME, "a positive time");
        let b = self.setting_number(file, key, hi, TIME, "a positive time");
        let (a, b) = (a?, b?);
        if a >= b {
            self.bad_setting(
                key,
                "a range with `a < b`",
                e.span,
                format!("{a} s .. {b} s"),
            );
            return None;
        }
        Some((a, b))
    }

    fn time_of_flight(&mut self, file: usize, e: &ast::Expr) -> Option<TimeOfFlight> {
        if let ExprKind::Call { func, args } = &e.kind {
            match func.name.as_str() {
                "search" => {
                    if args.len() != 1 || args[0].name.is_some() {
                        let d = Diagnostic::error(
                            "E0207",
                            "`search` takes one range: `search(20 s .. 150 s)`",
                            e.span,
                        )
                        .with_label("wrong arguments");
                        self.err(d);
                        return None;
                    }
                    let (lo, hi) = self.range(file, "search", &args[0].value)?;
                    return Some(TimeOfFlight::Search { lo, hi });
                }
                "free" => {
                    let mut guess = None;
                    let mut bounds = None;
                    let mut ok = true;
                    for a in args {
                        match &a.name {
                            Some(n) if n.name == "guess" => {
                                guess = self.setting_number(
                                    file,
                                    "guess",
                                    &a.value,
                                    TIME,
                                    "a positive time",
                                );
                                ok &= guess.is_some();
                            }
                            Some(n) => {
                                let d = Diagnostic::error("E0207", format!("`free` has no argument `{}`", n.name), n.span)
                                    .with_label("unknown named argument")
                                    .with_help("write `free(guess = 70 s)` or `free(guess = 70 s, 20 s .. 150 s)`");
                                self.err(d);
                                ok = false;
                            }
                            None => {
                                bounds = self.range(file, "free", &a.value);
                                ok &= bounds.is_some();
                            }
                        }
                    }
                    if !ok {
                        return None;
                    }
                    let Some(guess) = guess else {
                        let d = Diagnostic::error("E0207", "`free` needs `guess = …`", e.span)
                            .with_label("missing `guess`")
                            .with_help("write `free(guess = 70 s)`");
                        self.err(d);
                        return None;
                    };
                    return Some(TimeOfFlight::Free { guess, bounds });
                }
                _ => {}
            }
        }
        let x = self.setting_number(
            file,
            "time",
            e,
            TIME,
            "a positive time, `search(a .. b)` or `free(guess = …)`",
        )?;
        Some(TimeOfFlight::Fixed(x))
    }

    /// `step = …` gives N = round(tf / step) + 1 nodes for every tf the solve may try (the
    /// fixed tf, the top of a `search` bracket, a `free` guess): E0311 when that can pass
    /// [`MAX_NODES`], as `nodes = …` would, before anything is allocated.
    fn step_grid_within_cap(
        &mut self,
        step: f64,
        tf: TimeOfFlight,
        step_at: Span,
        time_at: Span,
    ) -> bool {
        let (tf_max, which) = match tf {
            TimeOfFlight::Fixed(tf) => (tf, "the time of flight"),
            TimeOfFlight::Search { hi, .. } => (hi, "the top of the search bracket"),
            TimeOfFlight::Free { guess, .. } => (guess, "the guess"),
        };
        // As `discretize::node_count` counts them.
        let intervals = (tf_max / step).round().max(1.0);
        if intervals.is_finite() && intervals + 1.0 <= MAX_NODES as f64 {
            return true;
        }
        let nodes = if intervals.is_finite() && intervals < 1e15 {
            format!("{} nodes", intervals as u64 + 1)
        } else {
            format!("about {} nodes", short(intervals))
        };
        let d = Diagnostic::error(
            "E0311",
            format!(
                "`step = {} s` makes {nodes}; at most {MAX_NODES}",
                short(step)
            ),
            step_at,
        )
        .with_label(format!("{} s steps", short(step)))
        .with_secondary(time_at, format!("{which} is {} s", short(tf_max)))
        .with_note(format!(
            "N = round(tf / step) + 1 nodes, and a grid holds at most {MAX_NODES}"
        ))
        .with_help(format!(
            "use a longer step (at least {} s here) or `nodes = …`",
            short(tf_max / (MAX_NODES - 1) as f64)
        ));
        self.err(d);
        false
    }

    pub fn horizon(
        &mut self,
        file: usize,
        fields: &[ast::Field],
        span: Span,
    ) -> Option<ir::Horizon> {
        let mut seen: Vec<(&str, Span)> = Vec::new();
        let mut grid: Option<Grid> = None;
        let mut grid_at: Option<Span> = None;
        let mut time = None;
        let mut time_at: Option<Span> = None;
        let mut method = None;
        let mut ok = true;
        for f in fields {
            let key = f.name.name.as_str();
            if !HORIZON_KEYS.contains(&key) {
                self.unknown_key("horizon", &f.name, HORIZON_KEYS);
                ok = false;
                continue;
            }
            if let Some((_, first)) = seen.iter().find(|(k, _)| *k == key) {
                let first = *first;
                self.duplicate(key, f.span, first);
                ok = false;
                continue;
            }
            seen.push((key, f.span));
            match key {
                "step" | "nodes" => {
                    if let Some(first) = grid_at {
                        let d = Diagnostic::error("E0212", "`step` and `nodes` both given", f.span)
                            .with_label("a second grid")
                            .with_secondary(first, "the grid is already set here")
                            .with_help("give either `step = 1 s` or `nodes = 60`");
                        self.err(d);
                        ok = false;
                        continue;
                    }
                    grid_at = Some(f.span);
                    grid = if key == "step" {
                        self.setting_number(
                            file,
                            "step",
                            &f.value,
                            TIME,
                            "a positive time (`step = 1 s`)",
                        )
                        .map(Grid::Step)
                    } else {
                        match self.setting_int(file, "nodes", &f.value, 2.0) {
                            Some(n) if n > MAX_NODES => {
                                let msg = format!("this is {n}; at most {MAX_NODES}");
                                self.bad_setting(
                                    "nodes",
                                    "a whole number from 2 to 100000",
                                    f.value.span,
                                    msg,
                                );
                                None
                            }
                            n => n.map(Grid::Nodes),
                        }
                    };
                    ok &= grid.is_some();
                }
                "time" => {
                    time = self.time_of_flight(file, &f.value);
                    time_at = Some(f.span);
                    ok &= time.is_some();
                }
                _ => {
                    let name = match &f.value.kind {
                        ExprKind::Name(n) => Some(n),
                        _ => None,
                    };
                    method = match name.map(|n| n.name.as_str()) {
                        Some("trapezoid") => Some(Discretization::Trapezoid),
                        Some("foh") => Some(Discretization::Foh),
                        Some("zoh") => Some(Discretization::Zoh),
                        other => {
                            let mut d = Diagnostic::error(
                                "E0311",
                                "`method` must be `trapezoid`, `foh` or `zoh`",
                                f.value.span,
                            )
                            .with_label("unknown discretization");
                            if let Some(s) = other.and_then(|o| suggest(o, METHODS.iter().copied()))
                            {
                                d = d.with_help(format!("did you mean `{s}`?"));
                            }
                            self.err(d);
                            ok = false;
                            None
                        }
                    };
                }
            }
        }
        if let (Some(Grid::Step(step)), Some(tf), Some(step_at), Some(time_at)) =
            (grid, time, grid_at, time_at)
        {
            ok &= self.step_grid_within_cap(step, tf, step_at, time_at);
        }
        if ok && time.is_none() {
            let d = Diagnostic::error("E0215", "`horizon` without `time`", span)
                .with_label("no `time = …`")
                .with_help("add `time = 72 s`, `time = search(20 s .. 150 s)` or `time = free(guess = 70 s)`");
            self.err(d);
        }
        if ok && grid.is_none() {
            let d = Diagnostic::error("E0215", "`horizon` without a grid", span)
                .with_label("no `step` or `nodes`")
                .with_help("add `step = 1 s` or `nodes = 60`");
            self.err(d);
        }
        Some(ir::Horizon {
            grid: grid?,
            time: time?,
            method,
            span,
        })
    }

    pub fn convexify(
        &mut self,
        file: usize,
        method: &ast::Ident,
        fields: Option<&[ast::Field]>,
    ) -> Option<ir::Convexify> {
        match method.name.as_str() {
            "lossless" | "auto" => {
                if let Some(f) = fields.and_then(|f| f.first()) {
                    let d = Diagnostic::error(
                        "E0211",
                        format!("`convexify {}` takes no settings", method.name),
                        f.name.span,
                    )
                    .with_label("unknown key")
                    .with_help("settings belong to `convexify successive { … }`");
                    self.err(d);
                    return None;
                }
                Some(if method.name == "auto" {
                    ir::Convexify::Auto
                } else {
                    ir::Convexify::Lossless
                })
            }
            "successive" => {
                let mut s = SuccessiveSettings::default();
                let mut seen: Vec<(&str, Span)> = Vec::new();
                let mut ok = true;
                for f in fields.unwrap_or(&[]) {
                    let key = f.name.name.as_str();
                    if !SUCCESSIVE_KEYS.contains(&key) {
                        self.unknown_key("successive", &f.name, SUCCESSIVE_KEYS);
                        ok = false;
                        continue;
                    }
                    if let Some((_, first)) = seen.iter().find(|(k, _)| *k == key) {
                        let first = *first;
                        self.duplicate(key, f.span, first);
                        ok = false;
                        continue;
                    }
                    seen.push((key, f.span));
                    let positive = "a positive number";
                    match key {
                        "iterations" => match self.setting_int(file, key, &f.value, 1.0) {
                            Some(n) => s.iterations = n,
                            None => ok = false,
                        },
                        _ => match self.setting_number(file, key, &f.value, Dim::NONE, positive) {
                            Some(x) if key == "trust_region" => s.trust_region = x,
                            Some(x) if key == "virtual_control" => s.virtual_control = x,
                            Some(x) => s.tolerance = x,
                            None => ok = false,
                        },
                    }
                }
                ok.then_some(ir::Convexify::Successive(s))
            }
            other => {
                let mut d = Diagnostic::error(
                    "E0211",
                    format!("unknown convexification `{other}`"),
                    method.span,
                )
                .with_label("expected `lossless`, `successive` or `auto`");
                if let Some(s) = suggest(other, CONVEXIFY.iter().copied()) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.err(d);
                None
            }
        }
    }

    pub fn solver(&mut self, file: usize, fields: &[ast::Field]) -> ir::SolverSettings {
        let mut out = ir::SolverSettings::default();
        let mut spans: Vec<Span> = Vec::new();
        let keys = runtime::Settings::keys();
        let names: Vec<&str> = keys.iter().map(|(k, _)| *k).collect();
        for f in fields {
            let key = f.name.name.as_str();
            let Some(&(_, kind)) = keys.iter().find(|(k, _)| *k == key) else {
                match runtime::FIXED_SETTINGS.iter().find(|(k, _)| *k == key) {
                    Some((_, why)) => {
                        let d = Diagnostic::error(
                            "E0211",
                            format!("`solver` setting `{key}` cannot be changed"),
                            f.name.span,
                        )
                        .with_label("not a setting of descent's solver")
                        .with_note(why.to_string())
                        .with_help("remove the line");
                        self.err(d);
                    }
                    None => self.unknown_key("solver", &f.name, &names),
                }
                continue;
            };
            if let Some(i) = out.entries.iter().position(|(k, _)| k == key) {
                let first = spans[i];
                self.duplicate(key, f.span, first);
                continue;
            }
            let value = match kind {
                SettingKind::Flag => match &f.value.kind {
                    ExprKind::Name(n) if n.name == "true" => Some(1.0),
                    ExprKind::Name(n) if n.name == "false" => Some(0.0),
                    ExprKind::Number {
                        value, unit: None, ..
                    } if *value == 0.0 || *value == 1.0 => Some(*value),
                    _ => self.bad_setting(
                        key,
                        "`true` or `false`",
                        f.value.span,
                        "not a boolean".into(),
                    ),
                },
                SettingKind::Integer => self.solver_number(file, key, &f.value, Dim::NONE),
                // `direct_solve_method = faer`: a name, stored as its index.
                SettingKind::Choice(options) => {
                    let name = match &f.value.kind {
                        ExprKind::Name(n) => Some(n.name.as_str()),
                        _ => None,
                    };
                    match name.and_then(|n| options.iter().position(|o| *o == n)) {
                        Some(i) => Some(i as f64),
                        None => {
                            let list: Vec<String> =
                                options.iter().map(|o| format!("`{o}`")).collect();
                            let mut d = Diagnostic::error(
                                "E0311",
                                format!("`{key}` must be {}", list.join(" or ")),
                                f.value.span,
                            )
                            .with_label(if name.is_some() {
                                "unknown option"
                            } else {
                                "not a name"
                            });
                            if let Some(s) = name.and_then(|o| suggest(o, options.iter().copied()))
                            {
                                d = d.with_help(format!("did you mean `{s}`?"));
                            }
                            self.err(d);
                            None
                        }
                    }
                }
                // `time_limit = 5 s`; a bare number is read as seconds.
                SettingKind::Real if key == "time_limit" => {
                    let bare = matches!(&f.value.kind, ExprKind::Number { unit: None, .. });
                    self.solver_number(file, key, &f.value, if bare { Dim::NONE } else { TIME })
                }
                SettingKind::Real => self.solver_number(file, key, &f.value, Dim::NONE),
            };
            // The runtime's own range check, here, so that the span is the value's.
            let value = value.and_then(|v| match runtime::Settings::default().apply(key, v) {
                Ok(()) => Some(v),
                Err(runtime::SettingError::BadValue { expected, .. }) => {
                    self.bad_setting(key, expected, f.value.span, format!("this is {v}"))
                }
                Err(e) => {
                    let d = Diagnostic::error("E0211", e.to_string(), f.name.span)
                        .with_label("refused by the solver");
                    self.err(d);
                    None
                }
            });
            if let Some(v) = value {
                out.entries.push((key.to_string(), v));
                spans.push(f.span);
            }
        }
        out
    }

    /// A scalar constant of dimension `dim` for a solver key (its range is the runtime's).
    fn solver_number(&mut self, file: usize, key: &str, e: &ast::Expr, dim: Dim) -> Option<f64> {
        let (t, v) = self.const_value(&Cx::constant(file), e)?;
        if t.shape != Shape::Scalar {
            let found = format!("this is {}", super::shape_name(t.shape));
            return self.bad_setting(key, "a number", e.span, found);
        }
        let dim_ok = v.dim == dim || !self.dims_on || (t.data[0] == 0.0 && v.bare);
        if !dim_ok {
            let found = if v.bare {
                "a bare number".to_string()
            } else {
                format!("this is `{}`", v.dim)
            };
            let want = if dim == TIME { "a time" } else { "a number" };
            return self.bad_setting(key, want, e.span, found);
        }
        Some(t.data[0])
    }
}

/// A number for a message: plain in 1e-3 .. 1e6 (at most 4 significant decimals), else in
/// exponent form (`1e-300`, not three hundred zeros).
fn short(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        let s = format!("{x:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{x:.3e}")
            .replace(".000e", "e")
            .replace("00e", "e")
            .replace("0e", "e")
    }
}
