//! Physical units: the table of LANGUAGE.md §2 and the reading of unit expressions.
//!
//! Terminology: a *unit* (`kN`) is a symbol with an SI *factor* (1000) and a *dimension*
//! ([`Dim`]: integer exponents of length, mass, time). Angles and `%` are dimensionless: `deg`
//! and `%` only scale. A unit expression (`kg*m^2`, `m/s^2`, `m^-1`) multiplies the factors
//! raised to their exponents and adds the dimensions times the exponents.

use dsl::ast::UnitExpr;
use dsl::{Diagnostic, Span};

use crate::ir::Dim;

/// One unit of the table: symbol, SI factor, dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub symbol: &'static str,
    pub factor: f64,
    pub dim: Dim,
    /// What it measures, for `descent explain` and hover.
    pub quantity: &'static str,
}

const fn d(length: i8, mass: i8, time: i8) -> Dim {
    Dim { length, mass, time }
}

/// Every unit of LANGUAGE.md §2. Exact SI definitions: 1 ft = 0.3048 m (international foot,
/// 1959), 1 lbf = 0.45359237 kg · 9.80665 m/s² = 4.4482216152605 N.
#[rustfmt::skip]
pub const UNITS: &[Unit] = &[
    // length
    Unit { symbol: "m", factor: 1.0, dim: d(1, 0, 0), quantity: "length" },
    Unit { symbol: "km", factor: 1e3, dim: d(1, 0, 0), quantity: "length" },
    Unit { symbol: "cm", factor: 1e-2, dim: d(1, 0, 0), quantity: "length" },
    Unit { symbol: "mm", factor: 1e-3, dim: d(1, 0, 0), quantity: "length" },
    Unit { symbol: "ft", factor: 0.3048, dim: d(1, 0, 0), quantity: "length" },
    // time
    Unit { symbol: "s", factor: 1.0, dim: d(0, 0, 1), quantity: "time" },
    Unit { symbol: "ms", factor: 1e-3, dim: d(0, 0, 1), quantity: "time" },
    Unit { symbol: "min", factor: 60.0, dim: d(0, 0, 1), quantity: "time" },
    Unit { symbol: "h", factor: 3600.0, dim: d(0, 0, 1), quantity: "time" },
    // mass
    Unit { symbol: "kg", factor: 1.0, dim: d(0, 1, 0), quantity: "mass" },
    // force
    Unit { symbol: "N", factor: 1.0, dim: d(1, 1, -2), quantity: "force" },
    Unit { symbol: "kN", factor: 1e3, dim: d(1, 1, -2), quantity: "force" },
    Unit { symbol: "lbf", factor: 4.4482216152605, dim: d(1, 1, -2), quantity: "force" },
    // pressure
    Unit { symbol: "Pa", factor: 1.0, dim: d(-1, 1, -2), quantity: "pressure" },
    Unit { symbol: "kPa", factor: 1e3, dim: d(-1, 1, -2), quantity: "pressure" },
    Unit { symbol: "bar", factor: 1e5, dim: d(-1, 1, -2), quantity: "pressure" },
    Unit { symbol: "mbar", factor: 1e2, dim: d(-1, 1, -2), quantity: "pressure" },
    // energy, power, frequency
    Unit { symbol: "J", factor: 1.0, dim: d(2, 1, -2), quantity: "energy" },
    Unit { symbol: "W", factor: 1.0, dim: d(2, 1, -3), quantity: "power" },
    Unit { symbol: "Hz", factor: 1.0, dim: d(0, 0, -1), quantity: "frequency" },
    // angles and ratios: dimensionless, they only scale
    Unit { symbol: "rad", factor: 1.0, dim: d(0, 0, 0), quantity: "angle" },
    Unit { symbol: "deg", factor: std::f64::consts::PI / 180.0, dim: d(0, 0, 0), quantity: "angle" },
    Unit { symbol: "%", factor: 0.01, dim: d(0, 0, 0), quantity: "ratio" },
];

/// The unit named `symbol` (case-sensitive: `N`, `kN`, `Pa`).
pub fn lookup(symbol: &str) -> Option<&'static Unit> {
    UNITS.iter().find(|u| u.symbol == symbol)
}

/// Largest magnitude of a dimension's exponent: a [`Dim`] keeps each in an `i8`, and −128
/// is left out so that every exponent can be negated.
pub const MAX_EXPONENT: i32 = 127;

/// SI factor and dimension of a unit expression; E0304 for an unknown unit symbol, E0105 for
/// an exponent past ±[`MAX_EXPONENT`] (`m^200/m^199` is not `m`: it does not fit).
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
pub fn eval_unit(unit: &UnitExpr) -> Result<(f64, Dim), Diagnostic> {
    let mut factor = 1.0;
    let mut dim = Dim::NONE;
    for f in &unit.factors {
        let Some(u) = lookup(&f.symbol) else {
            return Err(unknown_unit(&f.symbol, f.span));
        };
        factor *= u.factor.powi(f.exponent);
        if !(factor.is_finite() && factor > 0.0) {
            // `km^120` is 1e360 m^120: not a float (and `km^-120` would be 0).
            return Err(Diagnostic::error("E0105", "unit out of range", unit.span)
                .with_label("its size in SI units does not fit a 64-bit float")
                .with_note(format!(
                    "`{unit}` in SI units overflows a 64-bit float, or underflows to zero"
                )));
        }
        dim = u
            .dim
            .pow(f.exponent)
            .and_then(|d| dim.times(d))
            .ok_or_else(|| exponent_out_of_range(f.span))?;
    }
    Ok((factor, dim))
}

/// E0105 for a dimension whose exponent passes ±[`MAX_EXPONENT`].
pub fn exponent_out_of_range(span: Span) -> Diagnostic {
    Diagnostic::error("E0105", "unit exponent out of range", span)
        .with_label(format!(
            "a dimension's exponents must stay within ±{MAX_EXPONENT}"
        ))
        .with_note(
            "exponents are not saturated: `m^200 / m^199` would otherwise read as dimensionless",
        )
}

fn unknown_unit(symbol: &str, span: Span) -> Diagnostic {
    let names: Vec<&str> = UNITS.iter().map(|u| u.symbol).collect();
    let d = Diagnostic::error("E0304", format!("unknown unit `{symbol}`"), span)
        .with_label("not a unit")
        .with_note(format!("known units: {}", names.join(" ")));
    match super::suggest(symbol, names.iter().copied()) {
        Some(s) => d.with_help(format!("did you mean `{s}`?")),
        None => d,
    }
}

/// True when every unit symbol of `unit` is `%` (used to read `during` windows).
pub fn is_percent(unit: &UnitExpr) -> bool {
    unit.factors.len() == 1 && unit.factors[0].symbol == "%" && unit.factors[0].exponent == 1
}

impl Dim {
    /// Product of two quantities: exponents add. `None` past ±`MAX_EXPONENT`.
    pub fn times(self, o: Dim) -> Option<Dim> {
        let add = |a: i8, b: i8| exponent(a as i32 + b as i32);
        Some(Dim {
            length: add(self.length, o.length)?,
            mass: add(self.mass, o.mass)?,
            time: add(self.time, o.time)?,
        })
    }

    /// Quotient: exponents subtract.
    pub fn per(self, o: Dim) -> Option<Dim> {
        self.times(o.pow(-1)?)
    }

    /// Integer power: exponents scale.
    pub fn pow(self, k: i32) -> Option<Dim> {
        let s = |e: i8| exponent((e as i32).checked_mul(k)?);
        Some(Dim {
            length: s(self.length)?,
            mass: s(self.mass)?,
            time: s(self.time)?,
        })
    }

    /// Square root when every exponent is even.
    pub fn sqrt(self) -> Option<Dim> {
        let h = |e: i8| (e % 2 == 0).then_some(e / 2);
        Some(Dim {
            length: h(self.length)?,
            mass: h(self.mass)?,
            time: h(self.time)?,
        })
    }

    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }
}

fn exponent(e: i32) -> Option<i8> {
    (e.abs() <= MAX_EXPONENT).then_some(e as i8)
}

impl Dim {
    /// The SI unit reports and trajectory headers print: `N` for a force, nothing for a
    /// dimensionless quantity, else the dimension as displayed (`m/s^2`, `kg`, `1/s`).
    pub fn si_unit(self) -> String {
        const NEWTON: Dim = Dim {
            length: 1,
            mass: 1,
            time: -2,
        };
        if self == NEWTON {
            "N".to_string()
        } else if self.is_none() {
            String::new()
        } else {
            self.to_string()
        }
    }
}

/// `m/s^2`, `kg*m^2`, `s/m`, `1/s`; `1` for dimensionless. Mass, length, time in that order.
impl std::fmt::Display for Dim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts = [("kg", self.mass), ("m", self.length), ("s", self.time)];
        let show = |sym: &str, e: i16| {
            if e == 1 {
                sym.to_string()
            } else {
                format!("{sym}^{e}")
            }
        };
        let num: Vec<String> = parts
            .iter()
            .filter(|(_, e)| *e > 0)
            .map(|(s, e)| show(s, *e as i16))
            .collect();
        let den: Vec<String> = parts
            .iter()
            .filter(|(_, e)| *e < 0)
            .map(|(s, e)| show(s, -(*e as i16)))
            .collect();
        if num.is_empty() && den.is_empty() {
            return write!(f, "1 (dimensionless)");
        }
        let num = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        if den.is_empty() {
            write!(f, "{num}")
        } else {
            write!(f, "{num}/{}", den.join("/"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What reports print (the trajectory CSV's header units).
    #[test]
    fn si_units_of_report_columns() {
        let d = |length, mass, time| Dim { length, mass, time };
        assert_eq!(d(1, 1, -2).si_unit(), "N");
        assert_eq!(d(0, 0, 0).si_unit(), "");
        assert_eq!(d(1, 0, -2).si_unit(), "m/s^2");
        assert_eq!(d(0, 1, 0).si_unit(), "kg");
        assert_eq!(d(0, 0, -1).si_unit(), "1/s");
        assert_eq!(d(-1, 0, 1).si_unit(), "s/m");
        assert_eq!(d(2, 1, 0).si_unit(), "kg*m^2");
        assert_eq!(d(1, 1, -1).si_unit(), "kg*m/s");
    }
    use dsl::ast::UnitFactor;

    fn unit(factors: &[(&str, i32)]) -> UnitExpr {
        UnitExpr {
            factors: factors
                .iter()
                .map(|(s, e)| UnitFactor {
                    symbol: s.to_string(),
                    exponent: *e,
                    span: Span::default(),
                })
                .collect(),
            span: Span::default(),
        }
    }

    fn si(factors: &[(&str, i32)]) -> (f64, Dim) {
        eval_unit(&unit(factors)).expect("known units")
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn kilonewton_is_a_thousand_newtons() {
        let (f, dim) = si(&[("kN", 1)]);
        assert!(close(3.1 * f, 3100.0));
        assert_eq!(dim, si(&[("N", 1)]).1);
        assert_eq!(dim, si(&[("kg", 1), ("m", 1), ("s", -2)]).1);
    }

    #[test]
    fn km_per_s_is_1000_m_per_s() {
        let (f, dim) = si(&[("km", 1), ("s", -1)]);
        assert!(close(f, 1000.0));
        assert_eq!(dim, d(1, 0, -1));
    }

    #[test]
    fn degrees_scale_to_radians() {
        let (f, dim) = si(&[("deg", 1)]);
        assert!((27.0 * f - 0.47124).abs() < 1e-5);
        assert!(dim.is_none());
    }

    #[test]
    fn acceleration_and_inverse_speed_dims() {
        assert_eq!(si(&[("m", 1), ("s", -2)]).1, d(1, 0, -2));
        assert_eq!(si(&[("s", 1), ("m", -1)]).1, d(-1, 0, 1));
        assert_ne!(si(&[("m", 1), ("s", -2)]).1, si(&[("s", 1), ("m", -1)]).1);
        assert_eq!(si(&[("m", -1)]).1, d(-1, 0, 0));
        assert_eq!(si(&[("km", -1)]), (1e-3, d(-1, 0, 0)));
    }

    #[test]
    fn imperial_and_pressure_units() {
        assert!(close(si(&[("lbf", 1)]).0, 4.4482216152605));
        assert!(close(si(&[("ft", 1)]).0, 0.3048));
        assert!(close(si(&[("bar", 1)]).0, 1e5));
        assert_eq!(si(&[("bar", 1)]).1, si(&[("Pa", 1)]).1);
        assert!(close(80.0 * si(&[("%", 1)]).0, 0.8));
        assert_eq!(si(&[("kg", 1), ("m", 2)]).1, d(2, 1, 0));
        assert_eq!(si(&[("W", 1)]).1, si(&[("J", 1), ("s", -1)]).1);
    }

    #[test]
    fn unknown_unit_is_e0304_with_suggestion() {
        let e = eval_unit(&unit(&[("kn", 1)])).unwrap_err();
        assert_eq!(e.code, "E0304");
        assert!(e.help.unwrap_or_default().contains("kN"));
    }

    #[test]
    fn exponents_past_127_are_e0105_not_saturated() {
        let e = eval_unit(&unit(&[("m", 200), ("m", -199)])).unwrap_err();
        assert_eq!(e.code, "E0105");
        assert!(eval_unit(&unit(&[("m", -128)])).is_err());
        assert_eq!(si(&[("m", 127), ("m", -126)]).1, d(1, 0, 0));
        // N^64 is kg^64 m^64 s^-128: out of range.
        assert!(eval_unit(&unit(&[("N", 64)])).is_err());
        assert_eq!(d(100, 0, 0).times(d(28, 0, 0)), None);
        assert_eq!(d(100, 0, 0).per(d(-28, 0, 0)), None);
        assert_eq!(d(-127, 0, 0).per(d(1, 0, 0)), None);
        assert_eq!(d(2, 0, -1).pow(i32::MAX), None);
        assert_eq!(d(0, 0, -127).to_string(), "1/s^127");
        // In range as a dimension, out of range as a number.
        let e = eval_unit(&unit(&[("km", 120)])).unwrap_err();
        assert_eq!(e.code, "E0105");
        assert!(eval_unit(&unit(&[("km", -120)])).is_err());
        assert!(eval_unit(&unit(&[("km", 100)])).is_ok());
    }

    #[test]
    fn dims_print_like_units() {
        assert_eq!(d(1, 0, -2).to_string(), "m/s^2");
        assert_eq!(d(2, 1, 0).to_string(), "kg*m^2");
        assert_eq!(d(-1, 0, 1).to_string(), "s/m");
        assert_eq!(d(0, 0, -1).to_string(), "1/s");
        assert_eq!(d(0, 0, 0).sqrt(), Some(Dim::NONE));
        assert_eq!(d(2, 0, -2).sqrt(), Some(d(1, 0, -1)));
        assert_eq!(d(1, 0, 0).sqrt(), None);
    }
}
