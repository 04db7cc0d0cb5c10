//! The Titan parafoil missions (issue 12): `missions/lib/titan.descent` and the missions built
//! on it, checked against closed forms computed here by hand from refs/titan.md (Quadrelli et
//! al. 2019 Tables 3–4, the thesis's environment) and against propagations written here, not
//! against the solver's own numbers.

use runtime::ScvxStatus;

mod common;
use common::{inputs, load, solve_successive};

// Quadrelli 2019 Table 3 (final version) and Table 4, the thesis's S and mass (refs/titan.md).
const MASS: f64 = 201.4;
const AREA: f64 = 7.25;
const G: f64 = 1.352;
const RHO0: f64 = 5.43;
/// The thesis's printed scale height: 1000 m / 0.512.
const H: f64 = 1000.0 / 0.512;
const WIND: [f64; 2] = [0.3, 1.0];

/// Trim by hand: C_m0 + C_mα α = 0; C_L, C_D with the lines' ×1.3 and the payload's
/// 0.4 × 0.25 m² on S. Returns (α, C_L, C_D).
fn trim() -> (f64, f64, f64) {
    let alpha = 0.35 / 0.72;
    let cl = 0.091 + 0.90 * alpha;
    let cd = 1.3 * (0.25 + 0.12 * alpha * alpha) + 0.4 * 0.25 / AREA;
    (alpha, cl, cd)
}

/// Surface glide polar (horizontal, vertical airspeed) at trim:
/// V = √(2 m g / (ρ S √(C_L² + C_D²))), tan γ = C_D / C_L.
fn surface_polar() -> (f64, f64) {
    let (_, cl, cd) = trim();
    let v = (2.0 * MASS * G / (RHO0 * AREA * cl.hypot(cd))).sqrt();
    let gamma = cd.atan2(cl);
    (v * gamma.cos(), v * gamma.sin())
}

/// Altitude of the trim glide from h0 (ḣ = −V_z0 e^(h/2H), integrated by hand).
fn altitude(h0: f64, t: f64) -> f64 {
    let (_, vz) = surface_polar();
    -2.0 * H * ((-h0 / (2.0 * H)).exp() + vz * t / (2.0 * H)).ln()
}

fn polar_speed(h0: f64, t: f64) -> f64 {
    surface_polar().0 * (altitude(h0, t) / (2.0 * H)).exp()
}

/// RK4 of ẋ = u + W, u̇ = a with `a` linear between the nodes (first-order hold), from the
/// first node; returns x and u at the last node.
fn propagate_kinematic(t: &[f64], x0: [f64; 2], u0: [f64; 2], a: &[[f64; 2]]) -> [f64; 4] {
    let f = |s: [f64; 4], acc: [f64; 2]| [s[2] + WIND[0], s[3] + WIND[1], acc[0], acc[1]];
    let mut s = [x0[0], x0[1], u0[0], u0[1]];
    for k in 0..t.len() - 1 {
        let steps = 50;
        let dt = (t[k + 1] - t[k]) / steps as f64;
        let at = |i: f64| {
            let w = i / steps as f64;
            [
                a[k][0] + w * (a[k + 1][0] - a[k][0]),
                a[k][1] + w * (a[k + 1][1] - a[k][1]),
            ]
        };
        for i in 0..steps {
            let i = i as f64;
            let add = |s: [f64; 4], d: [f64; 4], h: f64| {
                [
                    s[0] + h * d[0],
                    s[1] + h * d[1],
                    s[2] + h * d[2],
                    s[3] + h * d[3],
                ]
            };
            let k1 = f(s, at(i));
            let k2 = f(add(s, k1, dt / 2.0), at(i + 0.5));
            let k3 = f(add(s, k2, dt / 2.0), at(i + 0.5));
            let k4 = f(add(s, k3, dt), at(i + 1.0));
            for j in 0..4 {
                s[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
    }
    s
}

/// Both kinematic missions, from the file's start and from three fixed draws of the start
/// (issue 12 item 3): the time of flight is the closed form by hand (to 1e-9 s), the
/// vehicle lands within 0.05 m of the target heading into the wind (196.7°, to 0.1°), the
/// turn rate |u × a| / ‖u‖² stays within 12°/s at every node (1e-9 rad/s), the speed holds the
/// band (or the polar, to 1e-5 relative) by hand at every node, and the controls propagated by
/// an RK4 written here land within 1 m of the solver's final position (and the solution's own
/// single-shooting check, runtime::propagate, agrees to 1 m).
#[test]
fn kinematic_glide_lands_on_target_into_the_wind() {
    let (_, vz0) = surface_polar();
    let h0 = 183.0;
    let tf = 2.0 * H * (1.0 - (-h0 / (2.0 * H)).exp()) / vz0;
    // The file's start and issue 12 item 3's three fixed draws inside the thesis's cross-range
    // (±10 m); tf is the closed form of the altitude alone.
    let starts = [
        None,
        Some([5.0, 8.0]),
        Some([-8.0, -3.0]),
        Some([10.0, 10.0]),
    ];
    for ((name, band), start) in [("Banded", 0.05), ("OnPolar", 0.0)]
        .into_iter()
        .flat_map(|mission| starts.map(|x0| (mission, x0)))
    {
        let m = load("parafoil_kinematic.descent", name);
        let mut x = inputs(&m);
        if let Some(x0) = start {
            let i = m.inputs.iter().position(|i| i.name == "x0").expect("x0");
            x[i].data = x0.to_vec();
        }
        let name = format!("{name} from {:?}", start.unwrap_or([9.0, -7.0]));
        let name = name.as_str();
        let s = solve_successive(&m, &x, &Default::default()).unwrap_or_else(|d| panic!("{d:#?}"));
        let details = s.successive().expect("successive details");
        assert_eq!(
            details.status,
            ScvxStatus::Converged,
            "{name}: {}",
            details.iteration_table()
        );
        assert!(common::assert_honest_successive(&s, 1e-5), "{name} optimal");
        assert!((s.tf - tf).abs() < 1e-9, "{name}: tf {} vs {tf}", s.tf);
        let last = s.nodes - 1;
        let x_f = s.state("x", last).expect("x");
        let u_f = s.state("u", last).expect("u");
        let miss = x_f[0].hypot(x_f[1]);
        assert!(miss < 0.05, "{name}: miss {miss} m");
        let into_wind = (-WIND[0]).atan2(-WIND[1]).to_degrees().rem_euclid(360.0);
        let heading = u_f[0].atan2(u_f[1]).to_degrees().rem_euclid(360.0);
        assert!(
            (heading - into_wind).abs() < 0.1,
            "{name}: heading {heading}° vs {into_wind}°"
        );
        let mut fastest_turn = 0.0_f64;
        let mut a = Vec::new();
        for k in 0..s.nodes {
            let u = s.state("u", k).expect("u");
            let ak = s.control("a", k).expect("a");
            let speed = u[0].hypot(u[1]);
            let v = polar_speed(h0, s.t[k]);
            assert!(
                speed <= v * (1.0 + 1e-5) && speed >= (1.0 - band) * v * (1.0 - 1e-5),
                "{name} node {k}: ‖u‖ {speed} outside the band below {v}"
            );
            let turn = (u[0] * ak[1] - u[1] * ak[0]).abs() / (speed * speed);
            assert!(
                turn <= 12f64.to_radians() + 1e-9,
                "{name} node {k}: turn rate {}°/s",
                turn.to_degrees()
            );
            fastest_turn = fastest_turn.max(turn);
            a.push([ak[0], ak[1]]);
        }
        let x0 = s.state("x", 0).expect("x");
        let u0 = s.state("u", 0).expect("u");
        let p = propagate_kinematic(&s.t, [x0[0], x0[1]], [u0[0], u0[1]], &a);
        let off = (p[0] - x_f[0]).hypot(p[1] - x_f[1]);
        assert!(
            off < 1.0,
            "{name}: propagation lands {off} m from the solver's end"
        );
        assert!(s.checks.final_state_error < 1.0, "{name}: {:?}", s.checks);
        eprintln!(
            "{name}: tf {:.3} s, objective {:.4}, miss {miss:.2e} m, heading {heading:.2}°, \
             fastest turn {:.2}°/s, propagation off {off:.2e} m, {} iterations",
            s.tf,
            s.objective[0],
            fastest_turn.to_degrees(),
            details.records.len()
        );
    }
}

/// Unpowered trim of the 3-DoF aerodynamic model (`parafoil_3dof` as `titan_gcold`'s `Ideal`
/// binds it: no wind, δs = 0, the pitch attitude that trims at C_m = 0): propagated by RK4
/// ([`propagate_model`], on the model's own compiled `der` equations) with the pull at zero from a
/// state 60 % too fast and too shallow, it settles on the analytic equilibrium of
/// refs/titan.md computed by hand: tan γ = C_D / C_L at the trim α and
/// V = √(2 m g / (ρ S √(C_L² + C_D²))) at the density of the altitude reached, both within 1 %
/// (measured after 120 s: V 0.25 % and tan γ 0.5 % off, the lag of a glide that slows as the
/// density grows on the way down, 1/√ρ with the printed 1.95 km scale height).
#[test]
fn three_dof_model_settles_on_the_analytic_trim_glide() {
    let m = load("titan_gcold.descent", "Ideal");
    let (_, cl, cd) = trim();
    let gamma_trim = cd.atan2(cl);
    let v_trim = |h: f64| {
        let rho = RHO0 * (-h / H).exp();
        (2.0 * MASS * G / (rho * AREA * cl.hypot(cd))).sqrt()
    };
    // 60 % faster than trim at 5° instead of 35.4° below the horizontal, heading north-east.
    let h0 = 1500.0;
    let (v0, g0) = (1.6 * v_trim(h0), 5f64.to_radians());
    let x0 = [
        0.0,
        0.0,
        h0,
        v0 * g0.cos() * 0.6,
        v0 * g0.cos() * 0.8,
        -v0 * g0.sin(),
    ];
    let out = propagate_model(&m, &x0, &[0.0; 3], 120.0, 0.01);
    let (x, t) = (out.last().expect("a state"), 120.0);
    let horizontal = x[3].hypot(x[4]);
    let speed = horizontal.hypot(x[5]);
    let gamma = (-x[5]).atan2(horizontal);
    let (want_v, want_gamma) = (v_trim(x[2]), gamma_trim);
    eprintln!(
        "trim: after {t:.0} s at h {:.1} m: V {speed:.4} m/s (analytic {want_v:.4}), \
         γ {:.3}° (analytic {:.3}°)",
        x[2],
        gamma.to_degrees(),
        want_gamma.to_degrees()
    );
    assert!(x[2] > 0.0, "still airborne: h {}", x[2]);
    assert!((speed / want_v - 1.0).abs() < 0.01, "V {speed} vs {want_v}");
    assert!(
        (gamma.tan() / want_gamma.tan() - 1.0).abs() < 0.01,
        "tan γ {} vs C_D/C_L {}",
        gamma.tan(),
        cd / cl
    );
    // Heading kept (no side force at β = 0): the track still points north-east.
    assert!((x[3].atan2(x[4]) - 0.6f64.atan2(0.8)).abs() < 1e-6);
}

/// G-COLD (`titan_gcold.descent`), both variants: optimal; soft landing on the target; the
/// pull within its bound and vertical at touchdown; α recomputed here from v − W and the trim
/// pitch (C_m = 0 trim by hand) within −10°..45° at every node; in the wind case the 45° glide
/// cone holds at every node, the last tenth approaches within 30° of into the wind (196.7°),
/// and part of the flight is a glide without effort (the thesis's finding: at least a quarter
/// of the nodes with the pull below 1e-3 m/s²); the solution's own single-shooting propagation
/// (runtime::propagate under the solved controls) lands within 1 m of the solver's end.
#[test]
fn gcold_lands_softly_within_its_bounds() {
    let (alpha_trim, cl, cd) = trim();
    let pitch = alpha_trim - cd.atan2(cl);
    for (name, wind) in [("Ideal", 0.0), ("Wind", 1.0)] {
        let m = load("titan_gcold.descent", name);
        let s = solve_successive(&m, &inputs(&m), &Default::default())
            .unwrap_or_else(|d| panic!("{d:#?}"));
        let details = s.successive().expect("successive details");
        assert!(common::assert_honest_successive(&s, 1e-5), "{name} optimal");
        let last = s.nodes - 1;
        let (r_f, v_f) = (
            s.state("r", last).expect("r"),
            s.state("v", last).expect("v"),
        );
        assert!(
            r_f.iter().chain(v_f).all(|c| c.abs() < 1e-6),
            "{name}: {r_f:?} {v_f:?}"
        );
        let u_f = s.control("u", last).expect("u");
        assert!(
            u_f[0].abs() < 1e-6 && u_f[1].abs() < 1e-6,
            "{name}: pull {u_f:?}"
        );
        let mut gliding = 0;
        for k in 0..s.nodes {
            let (r, v, u) = (
                s.state("r", k).expect("r"),
                s.state("v", k).expect("v"),
                s.control("u", k).expect("u"),
            );
            let pull = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            assert!(pull <= 2.0 * G + 1e-6, "{name} node {k}: pull {pull}");
            if pull < 1e-3 {
                gliding += 1;
            }
            let va = [v[0] - wind * WIND[0], v[1] - wind * WIND[1], v[2]];
            let alpha = pitch + (-va[2]).atan2((va[0] * va[0] + va[1] * va[1] + 1e-4).sqrt());
            assert!(
                (-10f64.to_radians() - 1e-6..=45f64.to_radians() + 1e-6).contains(&alpha),
                "{name} node {k}: α {}°",
                alpha.to_degrees()
            );
            if wind > 0.0 {
                assert!(
                    r[2] >= r[0].hypot(r[1]) - 1e-6,
                    "node {k}: outside the cone"
                );
                if s.t[k] >= 0.9 * s.tf && k < last {
                    let track = v[0].atan2(v[1]).to_degrees().rem_euclid(360.0);
                    assert!(
                        (track - 196.7).abs() < 30.0 + 0.1,
                        "node {k}: track {track}°"
                    );
                }
            }
        }
        if wind > 0.0 {
            assert!(
                4 * gliding >= s.nodes,
                "a glide phase: {gliding} of {} nodes",
                s.nodes
            );
        }
        assert!(s.checks.final_state_error < 1.0, "{name}: {:?}", s.checks);
        eprintln!(
            "{name}: tf {:.2} s, effort {:.3} m/s, {gliding} gliding nodes, propagation off \
             {:.2e}, {} iterations, {:.0} ms",
            s.tf,
            s.objective[0],
            s.checks.final_state_error,
            details.records.len(),
            s.timing.total
        );
    }
}

/// RK4 of a mission's compiled model under fixed controls `u` from `x0` over `seconds`
/// (step 5 ms); returns the state at the end and every second.
fn propagate_model(
    m: &compiler::ir::Mission,
    x0: &[f64],
    u: &[f64],
    seconds: f64,
    dt: f64,
) -> Vec<Vec<f64>> {
    use compiler::tape_build::build_dynamics_tape;
    use runtime::tape::DynamicsEval;
    let tape = build_dynamics_tape(m).expect("tape");
    let mut ev = DynamicsEval::new(&tape);
    let p: Vec<f64> = inputs(m).iter().flat_map(|i| i.data.clone()).collect();
    let mut f = |x: &[f64], t: f64| -> Vec<f64> {
        ev.eval(&tape, x, u, &p, t);
        ev.f().to_vec()
    };
    let n = x0.len();
    let mut x = x0.to_vec();
    let mut out = vec![x.clone()];
    let steps = (seconds / dt).round() as usize;
    for i in 0..steps {
        let t = i as f64 * dt;
        let k1 = f(&x, t);
        let at = |k: &[f64], h: f64| -> Vec<f64> { (0..n).map(|j| x[j] + h * k[j]).collect() };
        let k2 = f(&at(&k1, dt / 2.0), t + dt / 2.0);
        let k3 = f(&at(&k2, dt / 2.0), t + dt / 2.0);
        let k4 = f(&at(&k3, dt), t + dt);
        for j in 0..n {
            x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        if (i + 1) % ((1.0 / dt).round() as usize).max(1) == 0 {
            out.push(x.clone());
        }
    }
    out
}

/// Unpowered trim of the 6-DoF parafoil (`titan_6dof.descent`'s model, δs = δa = 0, in the
/// mission's constant wind, which leaves the air-relative glide unchanged):
/// propagated by RK4 (written here, on the model's compiled `der` equations, step 5 ms) from a
/// disturbed state — 30 % fast, 10° of roll, body rates of 0.1–0.2 rad/s — every mode settles
/// (the body rates below 1e-3 rad/s after 150 s: all stable; the lateral ones 1e-15, the pitch
/// rate 3e-4 as the glide keeps slowing with the density on the way down), ‖q‖ stays 1 to 1e-9, and the glide
/// is the analytic equilibrium at the canopy's settled angle of attack (α of the canopy's
/// air-relative velocity, plus the −12° rigging), tan γ = C_D / C_L and
/// V = √(2 m g / (ρ S √(C_L² + C_D²))), both within 1 % — in steady flight the apparent-mass and
/// gyroscopic terms vanish and the aerodynamic force alone holds the weight.
#[test]
fn six_dof_model_settles_on_a_stable_trim_glide() {
    let m = load("titan_6dof.descent", "Example");
    let h0 = 2000.0;
    let half = 5f64.to_radians();
    let x0 = [
        0.0,
        0.0,
        h0,
        6.0,
        0.0,
        -2.0,
        half.cos(),
        half.sin(),
        0.0,
        0.0,
        0.2,
        0.1,
        -0.1,
    ];
    let out = propagate_model(&m, &x0, &[0.0, 0.0], 150.0, 0.005);
    let x = out.last().expect("a state");
    let q = [x[6], x[7], x[8], x[9]];
    let qn = (q.iter().map(|c| c * c).sum::<f64>()).sqrt();
    assert!((qn - 1.0).abs() < 1e-9, "‖q‖ {qn}");
    let w = [x[10], x[11], x[12]];
    assert!(w.iter().all(|c| c.abs() < 1e-3), "body rates {w:?}");
    // Air-relative velocity (wind 0.3 east, 1.0 north: the mission's) in the body frame:
    // v_b = Rᵀ(q) v_A, with the canopy's rotation term ω × r_c gone with ω.
    let va = [x[3] - WIND[0], x[4] - WIND[1], x[5]];
    let (q0, q1, q2, q3) = (q[0] / qn, q[1] / qn, q[2] / qn, q[3] / qn);
    let r = [
        [
            1.0 - 2.0 * (q2 * q2 + q3 * q3),
            2.0 * (q1 * q2 - q0 * q3),
            2.0 * (q1 * q3 + q0 * q2),
        ],
        [
            2.0 * (q1 * q2 + q0 * q3),
            1.0 - 2.0 * (q1 * q1 + q3 * q3),
            2.0 * (q2 * q3 - q0 * q1),
        ],
        [
            2.0 * (q1 * q3 - q0 * q2),
            2.0 * (q2 * q3 + q0 * q1),
            1.0 - 2.0 * (q1 * q1 + q2 * q2),
        ],
    ];
    let vb: Vec<f64> = (0..3)
        .map(|j| (0..3).map(|i| r[i][j] * va[i]).sum())
        .collect();
    let alpha_canopy = (-vb[2]).atan2(vb[0]) - 12f64.to_radians();
    let cl = 0.091 + 0.90 * alpha_canopy;
    let cd = 1.3 * (0.25 + 0.12 * alpha_canopy * alpha_canopy) + 0.4 * 0.25 / AREA;
    let speed = (va[0] * va[0] + va[1] * va[1] + va[2] * va[2]).sqrt();
    let gamma = (-va[2]).atan2(va[0].hypot(va[1]));
    let rho = RHO0 * (-x[2] / H).exp();
    let want_v = (2.0 * MASS * G / (rho * AREA * cl.hypot(cd))).sqrt();
    eprintln!(
        "6-DoF trim at h {:.0} m: canopy α {:.2}°, V {speed:.4} (analytic {want_v:.4}) m/s, \
         tan γ {:.4} (C_D/C_L {:.4}), β {:.3}°",
        x[2],
        alpha_canopy.to_degrees(),
        gamma.tan(),
        cd / cl,
        (-vb[1]).atan2(vb[0].hypot(vb[2])).to_degrees()
    );
    assert!(x[2] > 0.0, "airborne");
    assert!((speed / want_v - 1.0).abs() < 0.01, "V {speed} vs {want_v}");
    assert!(
        (gamma.tan() / (cd / cl) - 1.0).abs() < 0.01,
        "tan γ {} vs {}",
        gamma.tan(),
        cd / cl
    );
}

/// The library's vehicle against refs/titan.md value by value (Quadrelli 2019 Table 3, final
/// version, and Table 4; S = 7.25 m², 201.4 kg), and the apparent masses against
/// Lissaman & Brown's formulas evaluated here by hand (B with AR², their form; at ρ0 =
/// 5.43 kg/m³), each to 1e-12 relative: read through a mission's inputs bound to the records.
#[test]
fn vehicle_and_apparent_masses_match_the_tables_and_the_formulas() {
    let (b, c, t, a) = (3.07_f64, 1.02_f64, 0.075_f64, 0.164_f64);
    let (ar, ts, as_) = (b / c, t / c, a / b);
    let rho = RHO0;
    let pi = std::f64::consts::PI;
    let expected: Vec<(&str, f64)> = vec![
        ("Parafoil.span", b),
        ("Parafoil.chord", c),
        ("Parafoil.thickness", t),
        ("Parafoil.canopy_height", a),
        ("Parafoil.line_length", 1.84),
        ("Parafoil.rigging", -12f64.to_radians()),
        ("Parafoil.anhedral", 47.74f64.to_radians()),
        ("Parafoil.harness", 1.0),
        ("Parafoil.canopy_mass", 1.4),
        ("Parafoil.payload_side", 0.5),
        ("Parafoil.payload_mass", 200.0),
        ("Parafoil.mass", MASS),
        ("Parafoil.area", AREA),
        ("Parafoil.CD0", 0.25),
        ("Parafoil.CDa2", 0.12),
        ("Parafoil.CDds", 0.1),
        ("Parafoil.CYb", -0.23),
        ("Parafoil.CL0", 0.091),
        ("Parafoil.CLa", 0.90),
        ("Parafoil.CLds", 0.15),
        ("Parafoil.Cm0", 0.35),
        ("Parafoil.Cma", -0.72),
        ("Parafoil.Cmq", -1.49),
        ("Parafoil.Clb", -0.036),
        ("Parafoil.Clp", -0.84),
        ("Parafoil.Clr", -0.082),
        ("Parafoil.Clda", -0.0035),
        ("Parafoil.Cnb", -0.0015),
        ("Parafoil.Cnp", -0.082),
        ("Parafoil.Cnr", -0.27),
        ("Parafoil.Cnda", 0.0115),
        ("Parafoil.CD_payload", 0.4),
        ("Parafoil.line_drag_factor", 1.3),
        ("Titan.surface_gravity", G),
        ("Titan.surface_density", RHO0),
        ("Titan.scale_height", H),
        (
            "ApparentMass.A",
            0.666 * rho * (1.0 + 8.0 / 3.0 * as_ * as_) * t * t * b,
        ),
        (
            "ApparentMass.B",
            0.267
                * rho
                * (1.0 + 2.0 * (as_ * as_ / (ts * ts)) * ar * ar * (1.0 - ts * ts))
                * t
                * t
                * c,
        ),
        (
            "ApparentMass.C",
            0.785 * rho * (1.0 + 2.0 * as_ * as_ * (1.0 - ts * ts)).sqrt() * ar / (1.0 + ar)
                * c
                * c
                * b,
        ),
        (
            "ApparentMass.IA",
            0.055 * rho * ar / (1.0 + ar) * c * c * b.powi(3),
        ),
        (
            "ApparentMass.IB",
            0.0308 * rho * ar / (1.0 + ar)
                * (1.0 + pi / 6.0 * (1.0 + ar) * ar * as_ * as_ * ts * ts)
                * c.powi(4)
                * b,
        ),
        (
            "ApparentMass.IC",
            0.0555 * rho * (1.0 + 8.0 * as_ * as_) * t * t * b.powi(3),
        ),
    ];
    let mut text = String::from(
        "import \"lib/titan.descent\"\nmission Values {\n    model glide_kinematic(h0 = 100 m)\n",
    );
    for (i, (name, _)) in expected.iter().enumerate() {
        text.push_str(&format!("    input v{i} = {name}\n"));
    }
    text.push_str(
        "    initial { x = [0, 0] m   u = [1, 0] m/s }\n    minimize 0\n    horizon { nodes = 3   time = 1 s }\n    convexify successive\n}\n",
    );
    let m = load_titan_inline(&text);
    for (i, (name, want)) in expected.iter().enumerate() {
        let got = m.inputs[i].value.data[0];
        assert!(
            (got - want).abs() <= 1e-12 * want.abs(),
            "{name}: {got} vs {want}"
        );
    }
    // The orders of magnitude the thesis states: C (normal) dominates, of the canopy mass's
    // order and below the payload's.
    let c_mass = expected
        .iter()
        .find(|e| e.0 == "ApparentMass.C")
        .expect("C")
        .1;
    assert!(c_mass > 1.4 && c_mass < 200.0, "C {c_mass}");
}

/// `titan_6dof.descent` · `Example` at its 50 nodes with the default settings, in at most 30
/// iterations (issue 12 item 5), landing as [`assert_six_dof_lands`] checks.
#[test]
fn six_dof_example_converges_at_fifty_nodes_and_lands() {
    let m = load("titan_6dof.descent", "Example");
    let x = inputs(&m);
    let s = solve_successive(&m, &x, &Default::default()).unwrap_or_else(|d| panic!("{d:#?}"));
    assert_eq!(s.nodes, 50);
    let iterations = s.successive().expect("successive details").records.len();
    assert!(iterations <= 30, "{iterations} iterations");
    assert_six_dof_lands("titan_6dof", &m, &x, &s);
}

/// A solved `titan_6dof.descent` · `Example` (inputs `x`): converged and `optimal` with every
/// constraint held at the nodes (relative 1e-5), and the solved brakes, interpolated linearly
/// between nodes (FOH) and flown open loop from r0, v0 by an RK4 written here on the model's
/// compiled `der` equations (step 2 ms, below the 1/70 s of the fastest body-rate mode), land
/// within 1 m of the target (the solver's r(tf) = 0) with ω within 1e-2 rad/s of 0; so does the
/// solution's own single-shooting check (runtime::propagate, step-size controlled), to 1 m of
/// the solver's final position. At the nodes: ‖q‖ = 1 (1e-5), the tilt within 60°, the body
/// rates within 60°/s, both brake lines in 0..1, and the canopy heading at tf into the wind
/// (196.70°, the direction of −W, to 0.1°). The touchdown is the glide's (the brakes cannot
/// stop a parafoil): a sink rate below 1.2 × the trim glide's at the surface, ω(tf) = 0.
fn assert_six_dof_lands(
    what: &str,
    m: &compiler::ir::Mission,
    x: &[compiler::ir::Tensor],
    s: &compiler::Solution,
) {
    let details = s.successive().expect("successive details");
    assert_eq!(details.status, ScvxStatus::Converged, "{what}");
    assert!(common::assert_honest_successive(s, 1e-5), "{what}: optimal");
    for k in 0..s.nodes {
        let q = s.state("q", k).expect("q");
        let w = s.state("w", k).expect("w");
        let (ds, da) = (
            s.control("ds", k).expect("ds")[0],
            s.control("da", k).expect("da")[0],
        );
        let qn = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((qn - 1.0).abs() < 1e-5, "{what}, node {k}: ‖q‖ {qn}");
        // The body z axis' angle from up: its inertial z component is 1 − 2(q1² + q2²).
        let up = (1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])) / (qn * qn);
        assert!(
            up >= 60f64.to_radians().cos() - 1e-6,
            "{what}, node {k}: tilt {up}"
        );
        let rate = w.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!(
            rate <= 60f64.to_radians() + 1e-6,
            "{what}, node {k}: ‖ω‖ {rate}"
        );
        for line in [ds + 0.5 * da, ds - 0.5 * da] {
            assert!(
                (-1e-6..=1.0 + 1e-6).contains(&line),
                "{what}, node {k}: line {line}"
            );
        }
    }
    let last = s.nodes - 1;
    let q = s.state("q", last).expect("q");
    // The canopy's forward (body x) axis in the inertial frame: first column of R(q).
    let fwd = [
        1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]),
        2.0 * (q[1] * q[2] + q[0] * q[3]),
    ];
    let heading = fwd[0].atan2(fwd[1]).to_degrees().rem_euclid(360.0);
    let into_wind = (-WIND[0]).atan2(-WIND[1]).to_degrees().rem_euclid(360.0);
    assert!(
        (heading - into_wind).abs() < 0.1,
        "{what}: heading {heading}° vs {into_wind}°"
    );
    let sink = -s.state("v", last).expect("v")[2];
    assert!(
        sink > 0.0 && sink < 1.2 * surface_polar().1,
        "{what}: touchdown sink {sink} m/s"
    );

    // Open-loop flight of the solved brakes.
    use compiler::tape_build::build_dynamics_tape;
    use runtime::tape::DynamicsEval;
    let tape = build_dynamics_tape(m).expect("tape");
    let mut ev = DynamicsEval::new(&tape);
    let p: Vec<f64> = x.iter().flat_map(|i| i.data.clone()).collect();
    let brakes = |k: usize| {
        [
            s.control("ds", k).expect("ds")[0],
            s.control("da", k).expect("da")[0],
        ]
    };
    let mut x: Vec<f64> = ["r", "v", "q", "w"]
        .iter()
        .flat_map(|name| s.state(name, 0).expect("state").to_vec())
        .collect();
    let n = x.len();
    let dt_node = s.tf / last as f64;
    let sub = (dt_node / 0.002).ceil() as usize;
    let h = dt_node / sub as f64;
    for k in 0..last {
        let (u0, u1) = (brakes(k), brakes(k + 1));
        for i in 0..sub {
            let mut f = |x: &[f64], lp: f64| -> Vec<f64> {
                let u = [u0[0] + lp * (u1[0] - u0[0]), u0[1] + lp * (u1[1] - u0[1])];
                ev.eval(&tape, x, &u, &p, (k as f64 + lp) * dt_node);
                ev.f().to_vec()
            };
            let (l0, l1) = (i as f64 / sub as f64, (i as f64 + 0.5) / sub as f64);
            let l2 = (i + 1) as f64 / sub as f64;
            let at = |k: &[f64], c: f64| -> Vec<f64> { (0..n).map(|j| x[j] + c * k[j]).collect() };
            let k1 = f(&x, l0);
            let k2 = f(&at(&k1, h / 2.0), l1);
            let k3 = f(&at(&k2, h / 2.0), l1);
            let k4 = f(&at(&k3, h), l2);
            for j in 0..n {
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
    }
    let miss = x[..3].iter().map(|c| c * c).sum::<f64>().sqrt();
    let rate = x[10..13].iter().map(|c| c * c).sum::<f64>().sqrt();
    eprintln!(
        "{what}: tf {:.3} s, effort {:.4}, {} iterations, open-loop miss {miss:.3e} m \
         (the check's {:.3e} m), ω(tf) {rate:.2e} rad/s, heading {heading:.2}°, sink {sink:.2} \
         m/s, {:.0} ms (the checks' propagation {:.0} ms)",
        s.tf,
        s.objective[0],
        details.records.len(),
        s.checks.final_state_error,
        s.timing.total,
        s.checks.propagation_ms
    );
    assert!(miss < 1.0, "{what}: open-loop miss {miss} m");
    assert!(rate < 1e-2, "{what}: open-loop ω(tf) {rate}");
    assert!(
        s.checks.final_state_error < 1.0,
        "{what}: the check's open-loop error {} m",
        s.checks.final_state_error
    );
}

// --- titan_6dof's three fixed draws (issue 12 item 3) ---

/// The three fixed draws of `titan_6dof.descent` inside refs/titan.md's ranges (altitude
/// 150–200 m, cross-range ±10 m, vertical speed −10…−7 m/s, horizontal 0…10 m/s):
/// (r0 m, v0 m/s).
const SIX_DOF_DRAWS: [([f64; 3], [f64; 3]); 3] = [
    ([5.0, 8.0, 160.0], [4.0, 3.0, -9.0]),
    ([-8.0, -3.0, 195.0], [0.0, 6.0, -7.5]),
    ([10.0, 10.0, 150.0], [10.0, 0.0, -10.0]),
];

/// `titan_6dof.descent` · `Example` from each draw of [`SIX_DOF_DRAWS`], default settings, the
/// guess of the file (which follows r0 and v0): each lands as [`assert_six_dof_lands`] checks.
#[test]
fn six_dof_draws_converge_and_land() {
    let m = load("titan_6dof.descent", "Example");
    for (i, (r0, v0)) in SIX_DOF_DRAWS.iter().enumerate() {
        let mut x = inputs(&m);
        for (input, value) in m.inputs.iter().zip(&mut x) {
            match input.name.as_str() {
                "r0" => value.data = r0.to_vec(),
                "v0" => value.data = v0.to_vec(),
                _ => {}
            }
        }
        let s = solve_successive(&m, &x, &Default::default()).unwrap_or_else(|d| panic!("{d:#?}"));
        assert_six_dof_lands(&format!("draw {}", i + 1), &m, &x, &s);
    }
}

// --- end of titan_6dof's draws ---

/// A mission text beside `missions/` (in memory) importing the Titan library, checked.
fn load_titan_inline(text: &str) -> compiler::ir::Mission {
    let dir = common::missions_dir().canonicalize().expect("missions/");
    let path = dir.join("inline.descent");
    let lib = dir.join("lib/titan.descent");
    let loader = compiler::source::MemoryLoader::default()
        .with(path.clone(), text)
        .with(
            lib.clone(),
            std::fs::read_to_string(&lib).expect("titan.descent"),
        );
    let r = compiler::check::check(&path, &loader);
    r.program
        .unwrap_or_else(|| panic!("{:#?}", r.diagnostics))
        .missions
        .remove(0)
}

/// Hamilton product of scalar-first quaternions.
fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// The 6-DoF state (r, v, q, w) at the trim glide and the reduced Jacobian there.
struct Linearization {
    /// Full state at trim, 13 entries.
    x: Vec<f64>,
    /// ∂ẏ/∂y for y = (v inertial, θ body-axis attitude error, w): 9 × 9, row-major.
    a: nalgebra::DMatrix<f64>,
}

/// The reduced Jacobian of the 6-DoF model at `x` from the full one `a_full` (13 × 13,
/// row-major): the position held (the density at its altitude frozen), the attitude by a
/// body-axis error q = q* ⊗ [1, θ/2], so ∂q/∂θ = ½ L(q*) [0; I] and θ̇ = 2 vec(q*⁻¹ ⊗ q̇)
/// (exact to first order where ω* = 0, as at a straight glide).
fn reduce(x: &[f64], a_full: &[f64]) -> nalgebra::DMatrix<f64> {
    let q = [x[6], x[7], x[8], x[9]];
    let conj = [q[0], -q[1], -q[2], -q[3]];
    // Columns of ∂x/∂y and rows of ∂y/∂ẋ, as maps between index sets.
    let mut to_full = nalgebra::DMatrix::<f64>::zeros(13, 9);
    let mut from_full = nalgebra::DMatrix::<f64>::zeros(9, 13);
    for i in 0..3 {
        to_full[(3 + i, i)] = 1.0;
        from_full[(i, 3 + i)] = 1.0;
        to_full[(10 + i, 6 + i)] = 1.0;
        from_full[(6 + i, 10 + i)] = 1.0;
        let mut e = [0.0; 4];
        e[1 + i] = 0.5;
        let dq = quat_mul(q, e);
        for (j, d) in dq.iter().enumerate() {
            to_full[(6 + j, 3 + i)] = *d;
        }
        for j in 0..4 {
            let mut unit = [0.0; 4];
            unit[j] = 1.0;
            from_full[(3 + i, 6 + j)] = 2.0 * quat_mul(conj, unit)[1 + i];
        }
    }
    let a = nalgebra::DMatrix::from_row_slice(13, 13, a_full);
    from_full * a * to_full
}

/// The unpowered straight trim glide (δs = δa = 0, no wind) of `parafoil_6dof` at altitude
/// `h`, heading east: propagated by RK4 to a steady glide from a disturbed state, turned to
/// heading 0 (a yaw rotation of v and q, an exact symmetry without wind), the position set to
/// [0, 0, h], then Newton on the reduced state (v, θ, w) with the tape's Jacobian, solved by
/// SVD (the heading is neutral: the Jacobian is singular along it) until ‖ẏ‖ < 1e-11.
/// The propagation only supplies Newton's start: the trim is the Newton root.
fn six_dof_trim(m: &compiler::ir::Mission, h: f64) -> Linearization {
    use compiler::tape_build::build_dynamics_tape;
    use runtime::tape::DynamicsEval;
    let half = 5f64.to_radians();
    let x0 = [
        0.0,
        0.0,
        h + 300.0,
        6.0,
        0.0,
        -2.0,
        half.cos(),
        half.sin(),
        0.0,
        0.0,
        0.2,
        0.1,
        -0.1,
    ];
    let settled = propagate_model(m, &x0, &[0.0, 0.0], 100.0, 0.01);
    let mut x = settled.last().expect("a state").clone();
    let heading = x[4].atan2(x[3]);
    let yaw = [(-heading / 2.0).cos(), 0.0, 0.0, (-heading / 2.0).sin()];
    let q = quat_mul(yaw, [x[6], x[7], x[8], x[9]]);
    let (c, s) = (heading.cos(), heading.sin());
    let v = [c * x[3] + s * x[4], -s * x[3] + c * x[4], x[5]];
    // The lateral remnants of the propagation (roll 1e-10, rates 1e-15) set to zero: a
    // wings-level state, which Newton's minimum-norm steps keep wings-level.
    let n = q[0].hypot(q[2]);
    x[..3].copy_from_slice(&[0.0, 0.0, h]);
    x[3..6].copy_from_slice(&[v[0], 0.0, v[2]]);
    x[6..10].copy_from_slice(&[q[0] / n, 0.0, q[2] / n, 0.0]);
    x[10] = 0.0;
    x[12] = 0.0;

    let tape = build_dynamics_tape(m).expect("tape");
    let mut ev = DynamicsEval::new(&tape);
    let p: Vec<f64> = inputs(m).iter().flat_map(|i| i.data.clone()).collect();
    let residual = |f: &[f64], x: &[f64]| -> nalgebra::DVector<f64> {
        let q = [x[6], x[7], x[8], x[9]];
        let dq = quat_mul([q[0], -q[1], -q[2], -q[3]], [f[6], f[7], f[8], f[9]]);
        nalgebra::DVector::from_vec(vec![
            f[3],
            f[4],
            f[5],
            2.0 * dq[1],
            2.0 * dq[2],
            2.0 * dq[3],
            f[10],
            f[11],
            f[12],
        ])
    };
    for _ in 0..50 {
        ev.eval(&tape, &x, &[0.0, 0.0], &p, 0.0);
        let g = residual(ev.f(), &x);
        if g.norm() < 1e-11 {
            break;
        }
        let j = reduce(&x, ev.a());
        let step = j.svd(true, true).solve(&(-g), 1e-9).expect("SVD solve");
        for i in 0..3 {
            x[3 + i] += step[i];
            x[10 + i] += step[6 + i];
        }
        let q = quat_mul(
            [x[6], x[7], x[8], x[9]],
            [1.0, step[3] / 2.0, step[4] / 2.0, step[5] / 2.0],
        );
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        for (j, c) in q.iter().enumerate() {
            x[6 + j] = c / n;
        }
    }
    ev.eval(&tape, &x, &[0.0, 0.0], &p, 0.0);
    let g = residual(ev.f(), &x);
    assert!(g.norm() < 1e-9, "trim residual {}", g.norm());

    // The tape's Jacobian against a central difference of its values (step 1e-6).
    let a_tape = ev.a().to_vec();
    let scale = a_tape.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    for j in 0..13 {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[j] += 1e-6;
        xm[j] -= 1e-6;
        ev.eval(&tape, &xp, &[0.0, 0.0], &p, 0.0);
        let fp = ev.f().to_vec();
        ev.eval(&tape, &xm, &[0.0, 0.0], &p, 0.0);
        let fm = ev.f().to_vec();
        for i in 0..13 {
            let fd = (fp[i] - fm[i]) / 2e-6;
            assert!(
                (fd - a_tape[i * 13 + j]).abs() <= 1e-6 * scale,
                "∂f{i}/∂x{j}: tape {} vs central difference {fd}",
                a_tape[i * 13 + j]
            );
        }
    }
    Linearization {
        a: reduce(&x, &a_tape),
        x,
    }
}

/// The 6-DoF parafoil (`parafoil_6dof`, δs = δa = 0, no wind) linearized at its straight
/// trim glide at the surface (ρ0 = 5.43 kg/m³, the density the apparent masses use) and at
/// 1.5 km: the tape's Jacobian (checked against a central difference in [`six_dof_trim`]) reduced
/// to y = (v, θ, ω) with the position held, eigenvalues by nalgebra's real Schur form.
///
/// - Symmetry: the longitudinal (v_east, v_up, θ_y, ω_y) and lateral (v_north, θ_x, θ_z,
///   ω_x, ω_z) blocks do not couple at a wings-level glide (to 1e-9 of the largest entry).
/// - One neutral mode (|λ| < 1e-9, lateral): the heading (rotating v and q about up is an exact
///   symmetry without wind); the position modes (east, north neutral; the altitude's slow drift
///   of the density) are held out of y. Every other mode is stable, Re λ < −0.1 /s.
/// - The rate dampings are what refs/titan.md's force and moment model gives by hand at the
///   trim's airspeed V and canopy α, within 1 %: roll ∂ṗ/∂p = [½ρVS·(b²/2)·C_lp +
///   ½ρVS·b·h·C_lβ − h²·½ρVS·(C_D + |C_Yβ|)] / J_x, the last term the canopy's drag and side
///   force at its arm h = 2.82 m above the centre of mass (J_x = I_xx + I_A + B h²); yaw
///   ∂ṙ/∂r = ½ρVS·(b²/2)·C_nr / (I_zz + I_C). This is the account of why ours are several times
///   Quadrelli's Table 5 (missions/README.md, Titan section).
#[test]
fn six_dof_linearized_modes_are_stable() {
    let m = load_titan_inline(
        "import \"lib/titan.descent\"\nmission Still {\n    model parafoil_6dof(wind_factor = 0)\n    initial { r = [0, 0, 100] m   v = [4, 0, -3] m/s   q = [1, 0, 0, 0]   w = [0, 0, 0] rad/s }\n    minimize 0\n    horizon { nodes = 3   time = 1 s }\n    convexify successive\n}\n",
    );
    let names = ["v_e", "v_n", "v_u", "θx", "θy", "θz", "ωx", "ωy", "ωz"];
    let lon = [0usize, 2, 4, 7];
    let lat = [1usize, 3, 5, 6, 8];
    for h in [0.0, 1500.0] {
        let lin = six_dof_trim(&m, h);
        let a = &lin.a;
        let scale = a.amax();
        for &i in &lon {
            for &j in &lat {
                assert!(
                    a[(i, j)].abs() < 1e-9 * scale && a[(j, i)].abs() < 1e-9 * scale,
                    "h {h}: {} and {} couple",
                    names[i],
                    names[j]
                );
            }
        }
        let block =
            |ix: &[usize]| nalgebra::DMatrix::from_fn(ix.len(), ix.len(), |i, j| a[(ix[i], ix[j])]);
        let mut neutral = 0;
        for (part, ix) in [("longitudinal", &lon[..]), ("lateral", &lat[..])] {
            let mut modes: Vec<_> = block(ix).complex_eigenvalues().iter().copied().collect();
            modes.sort_by(|x, y| x.re.total_cmp(&y.re));
            for l in &modes {
                if l.norm() < 1e-9 {
                    assert_eq!(part, "lateral", "h {h}: a neutral longitudinal mode");
                    neutral += 1;
                } else {
                    assert!(l.re < -0.1, "h {h}: {part} mode {l} not stable");
                }
                // The mode's make-up: |eigenvector| over the block's states.
                let shape = eigen_shape(&block(ix), *l);
                let share: Vec<String> = ix
                    .iter()
                    .zip(&shape)
                    .filter(|(_, s)| **s > 0.1)
                    .map(|(i, s)| format!("{} {s:.2}", names[*i]))
                    .collect();
                eprintln!(
                    "h {h:4} m {part:12}: λ = {:9.4} {:+8.4}i  ({})",
                    l.re,
                    l.im,
                    share.join(", ")
                );
            }
        }
        assert_eq!(neutral, 1, "h {h}: one neutral mode, the heading");

        // Rate dampings by hand at the trim's air-relative state (no wind: v is v_A).
        let x = &lin.x;
        let (q0, q2) = (x[6], x[8]);
        let pitch = 2.0 * q2.atan2(q0);
        let vb = [
            pitch.cos() * x[3] - pitch.sin() * x[5],
            pitch.sin() * x[3] + pitch.cos() * x[5],
        ];
        let speed = vb[0].hypot(vb[1]);
        let alpha_canopy = (-vb[1]).atan2(vb[0]) - 12f64.to_radians();
        let cd_canopy = 1.3 * (0.25 + 0.12 * alpha_canopy * alpha_canopy);
        let rho = RHO0 * (-h / H).exp();
        let k = 0.5 * rho * speed * AREA;
        let (b, c) = (3.07, 1.02);
        let arm = 2.84 - 1.4 * 2.84 / MASS;
        let rho_am = RHO0;
        let (ar, ts, as_, t) = (b / c, 0.075 / c, 0.164 / b, 0.075);
        let b_mass = 0.267
            * rho_am
            * (1.0 + 2.0 * (as_ * as_ / (ts * ts)) * ar * ar * (1.0 - ts * ts))
            * t
            * t
            * c;
        let i_a = 0.055 * rho_am * ar / (1.0 + ar) * c * c * b * b * b;
        let i_c = 0.0555 * rho_am * (1.0 + 8.0 * as_ * as_) * t * t * b * b * b;
        let payload_z = 1.4 * 2.84 / MASS;
        let ixx =
            200.0 * 0.25 / 6.0 + 1.4 * (arm * arm + b * b / 12.0) + 200.0 * payload_z * payload_z;
        let izz = 200.0 * 0.25 / 6.0 + 1.4 * (b * b + c * c) / 12.0;
        let jx = ixx + i_a + b_mass * arm * arm;
        let roll_clp = k * b * b / 2.0 * -0.84 / jx;
        let roll_clb = k * b * arm * -0.036 / jx;
        let roll_arm = -arm * arm * k * (cd_canopy + 0.23) / jx;
        let roll = roll_clp + roll_clb + roll_arm;
        let yaw = k * b * b / 2.0 * -0.27 / (izz + i_c);
        eprintln!(
            "h {h} m: V {speed:.3} m/s, canopy α {:.2}°, J_x {jx:.2} kg·m²; roll damping {:.3} /s \
             (tape) = C_lp {roll_clp:.3} + canopy force at the arm {roll_arm:.3} + C_lβ \
             {roll_clb:.3} = {roll:.3} by hand; yaw {:.3} (tape) vs C_nr {yaw:.3}",
            alpha_canopy.to_degrees(),
            a[(6, 6)],
            a[(8, 8)]
        );
        assert!(
            (a[(6, 6)] / roll - 1.0).abs() < 0.01,
            "roll damping {} vs {roll}",
            a[(6, 6)]
        );
        assert!(
            (a[(8, 8)] / yaw - 1.0).abs() < 0.01,
            "yaw damping {} vs {yaw}",
            a[(8, 8)]
        );
    }
}

/// |eigenvector| of `a` for eigenvalue `l`, normalized to the largest entry 1: the null vector of
/// the real 2n × 2n form [[A − Re λ, Im λ], [−Im λ, A − Re λ]] (by SVD), magnitudes combined.
fn eigen_shape(a: &nalgebra::DMatrix<f64>, l: nalgebra::Complex<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut m = nalgebra::DMatrix::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        for j in 0..n {
            let d = a[(i, j)] - if i == j { l.re } else { 0.0 };
            m[(i, j)] = d;
            m[(n + i, n + j)] = d;
        }
        m[(i, n + i)] = l.im;
        m[(n + i, i)] = -l.im;
    }
    let svd = m.svd(false, true);
    let v_t = svd.v_t.expect("V");
    let smallest = svd.singular_values.imin();
    let z = v_t.row(smallest);
    let mag: Vec<f64> = (0..n).map(|i| z[i].hypot(z[n + i])).collect();
    let top = mag.iter().fold(0.0_f64, |m, x| m.max(*x));
    mag.iter().map(|x| x / top).collect()
}

/// `--plot` of the Titan missions (issue 12 item 3), SVG text parsed for the panels: the
/// kinematic model (a 2-vector position) is drawn at the altitude of its closed-form law
/// (checked by hand at every node to 1e-9 m), with the wind arrows (the table's 1.04 m/s), its
/// heading (ending into the wind, −163.3° = 196.7°, to 0.1°), turn rate and control panels;
/// G-COLD's wind case has α, γ and heading panels (β ≡ 0 in the 3-DoF model is a constant,
/// not a node-wise output) with α's bounds from the constraints
/// (−10°, 45°) and the wind at every node the table's [0.3, 1.0, 0] m/s; the ideal case
/// (wind_factor = 0) draws no wind arrows.
#[test]
fn titan_plots_show_ground_track_wind_and_angle_panels() {
    let dir = std::env::temp_dir().join(format!("descent-titan-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let cases: [(&str, &str, &[&str]); 3] = [
        (
            "parafoil_kinematic.descent",
            "Banded",
            &[
                "Side view",
                "Top view",
                "purple: wind, up to 1.04 m/s",
                "Ground speed",
                "altitude_now",
                "heading [deg]",
                "turn_rate",
                "Control ‖a‖",
            ],
        ),
        (
            "titan_gcold.descent",
            "Wind",
            &[
                "purple: wind, up to 1.04 m/s",
                "Thrust magnitude",
                "angle_of_attack [deg]",
                "flight_path_angle [deg]",
                "heading [deg]",
                "glide slope",
            ],
        ),
        (
            "titan_gcold.descent",
            "Ideal",
            &["Top view (arrows: thrust", "angle_of_attack [deg]"],
        ),
    ];
    for (file, name, words) in cases {
        let m = load(file, name);
        let s = solve_successive(&m, &inputs(&m), &Default::default())
            .unwrap_or_else(|d| panic!("{d:#?}"));
        let path = dir.join(format!("{name}.svg"));
        s.plot(&path).expect("plot");
        let svg = std::fs::read_to_string(&path).expect("svg");
        for w in words {
            assert!(svg.contains(w), "{file} {name}: no `{w}` in the SVG");
        }
        let fig = s.plot_data().expect("figure");
        let panel = |c: &str| {
            fig.panels
                .iter()
                .find(|p| p.caption == c)
                .unwrap_or_else(|| panic!("{name}: no panel {c}"))
        };
        match name {
            "Banded" => {
                for (k, p) in fig.position.iter().enumerate() {
                    let want = altitude(183.0, s.t[k]);
                    assert!((p[2] - want).abs() < 1e-9, "node {k}: h {} vs {want}", p[2]);
                }
                let last = *panel("heading").values.last().expect("heading");
                let into = (-WIND[0]).atan2(-WIND[1]).to_degrees();
                assert!(
                    (last - into).abs() < 0.1,
                    "final heading {last}° vs {into}°"
                );
                assert!(fig.wind.iter().all(|w| *w == [WIND[0], WIND[1], 0.0]));
            }
            "Wind" => {
                let lims: Vec<f64> = panel("angle_of_attack")
                    .limits
                    .iter()
                    .map(|l| l.1)
                    .collect();
                assert_eq!(lims.len(), 2, "{:?}", panel("angle_of_attack").limits);
                assert!((lims[0] + 10.0).abs() < 1e-9 && (lims[1] - 45.0).abs() < 1e-9);
                assert!(fig.wind.iter().all(|w| *w == [WIND[0], WIND[1], 0.0]));
            }
            _ => assert!(fig.wind.iter().all(|w| *w == [0.0; 3])),
        }
        eprintln!(
            "{name}: {:?}",
            fig.panels.iter().map(|p| &p.caption).collect::<Vec<_>>()
        );
    }
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// The gale mission: a glide model in a wind table `Gale` of `speed` m/s from the south.
fn gale_text(speed: f64) -> String {
    GALE.replace("[0, 6]", &format!("[0, {speed}]"))
}

const GALE: &str = "import \"lib/titan.descent\"\nconst h0 = 183 m\ndef polar_speed(time) = glide_speed(glide_altitude(h0, time))\ntable Gale(h: m) -> vec2[m/s] {\n    0 m => [0, 6]\n    200 m => [0, 6]\n}\nmodel gale_glide {\n    state x: vec2[m]\n    state u: vec2[m/s]\n    control a: vec2[m/s^2]\n    der x = u + Gale(glide_altitude(h0, t))\n    der u = a\n}\nmission IntoGale {\n    model gale_glide\n    initial { x = [9, -7] m   u = polar_speed(0 s) * [1, 0] }\n    final {\n        x = [0, 0] m\n        dot(u, [0, -1]) >= 0.9 * surface_glide_speed\n    }\n    minimize norm(final(x)) + 1 s * integral(norm(a))\n    subject to {\n        norm(u) <= polar_speed(t)\n        norm(a) <= 12 deg/s * polar_speed(t)\n    }\n    horizon { nodes = 31   time = glide_time(h0) }\n    convexify successive\n}\n";

/// A wind table that makes the into-wind landing impossible (issue 12, bad input): a 6 m/s
/// gale from the south, faster than the 3.9 m/s airspeed, with the touchdown heading into it.
/// Flying south at full airspeed the whole 66.8 s still drifts 66.8 · (6 − 3.9) ≈ 140 m north,
/// and the start is only 7 m south of the target: no trajectory lands (by hand, from the
/// airspeed bound, the dynamics and the two ends). The mission is convex (affine dynamics,
/// fixed tf, convex constraints), so the subproblem without virtual control is the mission's
/// own problem at the nodes: successive convexification reports `infeasible` (E0601) from
/// Clarabel's certificate and names the constraints of the hand argument. The same mission in
/// a 2 m/s wind (slower than the airspeed) is not claimed infeasible: it solves `optimal`.
#[test]
fn gale_against_the_into_wind_landing_is_infeasible_with_the_constraints_named() {
    let text = gale_text(6.0);
    let m = load_titan_inline(&text);
    // The bound by hand: the most southward drift the airspeed allows falls short.
    let tf = 2.0 * H * (1.0 - (-183.0 / (2.0 * H)).exp()) / surface_polar().1;
    let fastest = polar_speed(183.0, 0.0);
    assert!(
        tf * (6.0 - fastest) > 7.0 + 100.0,
        "the gale wins by > 100 m"
    );
    let s = compiler::successive::solve(&m, &inputs(&m), &Default::default())
        .unwrap_or_else(|d| panic!("{d:#?}"));
    assert_eq!(s.status, runtime::ReportStatus::Infeasible);
    let d = s
        .diagnostics
        .iter()
        .find(|d| d.code == "E0601")
        .expect("E0601");
    let named: Vec<&str> = d
        .secondary
        .iter()
        .map(|l| &text[l.span.start as usize..l.span.end as usize])
        .collect();
    eprintln!("gale: {named:?} / {:?}", d.secondary);
    // The final position (the target) and the airspeed bound are in the conflict.
    assert!(
        named.iter().any(|t| t.contains("x = [0, 0] m")),
        "{named:?}"
    );
    assert!(
        named
            .iter()
            .any(|t| t.contains("norm(u) <= polar_speed(t)")),
        "{named:?}"
    );
    // Through the library facade it is the error a lossless infeasibility is.
    let err = compiler::solve_ir(&m, &inputs(&m), &Default::default()).expect_err("infeasible");
    assert!(
        matches!(err, compiler::SolveError::Infeasible { .. }),
        "{err}"
    );

    let text = gale_text(2.0);
    let m = load_titan_inline(&text);
    let s = compiler::successive::solve(&m, &inputs(&m), &Default::default())
        .unwrap_or_else(|d| panic!("{d:#?}"));
    assert_eq!(s.status, runtime::ReportStatus::Optimal);
}

/// The gale mission with its tf searched over 20–90 s: flying south at full airspeed for even
/// the shortest tf still drifts 20 s · (6 − 3.9) m/s ≈ 42 m north against a 7 m start (by
/// hand, as in the fixed-tf case), so no tf lands. Each tf is a convex problem (affine dynamics,
/// fixed tf), proven infeasible from Clarabel's certificate; the search stops after
/// `UNANSWERED_LIMIT` of them and reports E0601, saying it tried them all — through the
/// facade the error a lossless infeasibility is.
#[test]
fn gale_searched_over_tf_is_proven_infeasible_at_every_tf_tried() {
    use compiler::successive::search::UNANSWERED_LIMIT;
    let text = gale_text(6.0).replacen("time = glide_time(h0)", "time = search(20 s .. 90 s)", 1);
    let m = load_titan_inline(&text);
    assert!(
        20.0 * (6.0 - polar_speed(183.0, 0.0)) > 7.0 + 30.0,
        "the gale wins by > 30 m at the shortest tf"
    );
    let opts = compiler::Options {
        successive: compiler::successive::Options {
            iterations: Some(10),
            ..Default::default()
        },
        ..Default::default()
    };
    let err = compiler::solve_ir(&m, &inputs(&m), &opts).expect_err("infeasible");
    let compiler::SolveError::Infeasible { diagnostic, report } = err else {
        panic!("{err}")
    };
    assert_eq!(report.status, runtime::ReportStatus::Infeasible);
    assert_eq!(report.search.len(), UNANSWERED_LIMIT, "{:?}", report.search);
    assert!(report
        .search
        .iter()
        .all(|t| t.status == runtime::ReportStatus::Infeasible && (20.0..=90.0).contains(&t.tf)));
    assert_eq!(diagnostic.code, "E0601");
    assert!(
        diagnostic
            .notes
            .iter()
            .any(|n| n.contains(&format!("tried {UNANSWERED_LIMIT} values"))),
        "{:?}",
        diagnostic.notes
    );
}

/// The thesis's tf search (§5.2.5) through the CLI: `WindSearch` is `Wind` with
/// `time = search(20 s .. 150 s)`, a golden-section search over fixed-tf SCvx solves. It lands
/// softly with its constraints held, lists every tf it tried, and finds at least the effort of
/// `Wind`'s free tf (time dilation) — less, in fact: from the straight-line reference at fixed
/// tf the loop reaches another local optimum than the dilated loop from its 60 s guess
/// (missions/README.md, "tf by golden-section search").
#[test]
fn gcold_tf_search_through_the_cli() {
    let path = common::missions_dir().join("titan_gcold.descent");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_descent"))
        .args([
            "solve",
            path.to_str().expect("path"),
            "--mission",
            "WindSearch",
            "--json",
        ])
        .output()
        .expect("run descent");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["status"], "optimal");
    assert_eq!(v["method"], "successive");
    let tf = v["tf"].as_f64().expect("tf");
    let effort = v["objective"][0].as_f64().expect("objective");
    for s in ["r", "v"] {
        let f = v["final"][s].as_array().expect("final state");
        assert!(
            f.iter().all(|c| c.as_f64().expect("number").abs() < 1e-6),
            "{s}: {f:?}"
        );
    }
    assert!(
        v["max_relative_violation"]["constraints"]
            .as_f64()
            .expect("violation")
            <= 1e-5
    );
    let search = v["search"].as_array().expect("the search's tf values");
    assert!(search.len() >= 8, "{search:?}");
    let mut outer = 0;
    for t in search {
        assert!(
            (20.0..=150.0).contains(&t["tf"].as_f64().expect("tf")),
            "{t}"
        );
        outer += t["iterations"]["outer"].as_u64().expect("iterations");
    }
    assert_eq!(v["iterations"]["outer"].as_u64(), Some(outer));
    let chosen = search
        .iter()
        .find(|t| t["tf"].as_f64() == Some(tf))
        .expect("the chosen tf is among those tried");
    assert_eq!(chosen["status"], "optimal");
    // The loop's own objective at the chosen tf, and the report's (evaluated from the IR on
    // the trajectory), agree to rounding; no optimal tf tried is better.
    let chosen_effort = chosen["objective"].as_f64().expect("objective");
    assert!(
        (chosen_effort - effort).abs() <= 1e-9 * effort,
        "{chosen_effort} vs {effort}"
    );
    assert!(search.iter().all(|t| t["status"] != "optimal"
        || t["objective"].as_f64().expect("objective") >= chosen_effort));

    let m = load("titan_gcold.descent", "Wind");
    let free =
        solve_successive(&m, &inputs(&m), &Default::default()).unwrap_or_else(|d| panic!("{d:#?}"));
    eprintln!(
        "search: tf {tf} s, effort {effort}, {} tf values, {outer} SCvx iterations; free tf: {} s, effort {}, {} iterations",
        search.len(),
        free.tf,
        free.objective[0],
        free.iterations.outer
    );
    assert!(free.is_optimal());
    assert!(
        (tf - free.tf).abs() < 2.0,
        "search {tf} s, free {} s",
        free.tf
    );
    assert!(
        effort <= free.objective[0],
        "search {effort}, free {}",
        free.objective[0]
    );
}

// ---------------------------------------------------------------------------------------------
// G-COLD at three fixed draws (issue 12 item 3), inside refs/titan.md's ranges.

/// The draws: (name, r0, v0).
const GCOLD_DRAWS: [(&str, [f64; 3], [f64; 3]); 3] = [
    ("A", [5.0, 8.0, 160.0], [4.0, 3.0, -9.0]),
    ("B", [-8.0, -3.0, 195.0], [0.0, 6.0, -7.5]),
    ("C", [10.0, 10.0, 150.0], [10.0, 0.0, -10.0]),
];

/// The 3-DoF model's angle of attack (lib/titan.descent, written here from refs/titan.md):
/// pitch plus the air-relative flight-path angle below the horizontal.
fn gcold_alpha(v: &[f64], wind: f64) -> f64 {
    let (alpha_trim, cl, cd) = trim();
    let pitch = alpha_trim - cd.atan2(cl);
    let va = [v[0] - wind * WIND[0], v[1] - wind * WIND[1], v[2]];
    pitch + (-va[2]).atan2((va[0] * va[0] + va[1] * va[1] + 1e-4).sqrt())
}

/// RK4 (written here, 40 steps per interval) of the mission's compiled `der` equations under
/// the solved pull held first order between the nodes, from the first node; the final state.
fn propagate_foh(m: &compiler::ir::Mission, s: &compiler::Solution) -> Vec<f64> {
    use compiler::tape_build::build_dynamics_tape;
    use runtime::tape::DynamicsEval;
    let tape = build_dynamics_tape(m).expect("tape");
    let mut ev = DynamicsEval::new(&tape);
    let p: Vec<f64> = s.inputs().iter().flat_map(|i| i.data.clone()).collect();
    let (nx, nu) = (s.n_x, s.n_u);
    let mut x = s.x[..nx].to_vec();
    for k in 0..s.nodes - 1 {
        let (t0, t1) = (s.t[k], s.t[k + 1]);
        let (ua, ub) = (&s.u[k * nu..(k + 1) * nu], &s.u[(k + 1) * nu..(k + 2) * nu]);
        let steps = 40;
        let h = (t1 - t0) / steps as f64;
        let mut f = |x: &[f64], t: f64| -> Vec<f64> {
            let w = (t - t0) / (t1 - t0);
            let u: Vec<f64> = (0..nu).map(|j| (1.0 - w) * ua[j] + w * ub[j]).collect();
            ev.eval(&tape, x, &u, &p, t);
            ev.f().to_vec()
        };
        for i in 0..steps {
            let t = t0 + i as f64 * h;
            let at = |x: &[f64], k: &[f64], c: f64| -> Vec<f64> {
                (0..nx).map(|j| x[j] + c * k[j]).collect()
            };
            let k1 = f(&x, t);
            let k2 = f(&at(&x, &k1, h / 2.0), t + h / 2.0);
            let k3 = f(&at(&x, &k2, h / 2.0), t + h / 2.0);
            let k4 = f(&at(&x, &k3, h), t + h);
            for j in 0..nx {
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
    }
    x
}

/// Each draw under `Ideal` and `Wind`: where the drawn initial velocity already breaks the
/// α bound (α(0) from r0, v0 computed here: A 53.4° and 57.4°, B-Wind 48.7° against 45°), no
/// trajectory exists and the status is `infeasible` with E0601 on that constraint; every
/// other solves `optimal` and lands softly with the pull, α and the glide cone in bounds at
/// every node, and the solved pull, flown open loop by RK4 from r0, v0, lands within 1 m.
#[test]
fn gcold_draws_solve_or_are_shown_infeasible_at_the_start() {
    let lo = -10f64.to_radians();
    let hi = 45f64.to_radians();
    let source = std::fs::read_to_string(common::missions_dir().join("titan_gcold.descent"))
        .expect("mission file");
    let mut summary = Vec::new();
    for (draw, r0, v0) in GCOLD_DRAWS {
        for (name, wind) in [("Ideal", 0.0), ("Wind", 1.0)] {
            let m = load("titan_gcold.descent", name);
            let mut x = inputs(&m);
            for (i, input) in m.inputs.iter().enumerate() {
                match input.name.as_str() {
                    "r0" => x[i].data = r0.to_vec(),
                    "v0" => x[i].data = v0.to_vec(),
                    _ => {}
                }
            }
            let s =
                solve_successive(&m, &x, &Default::default()).unwrap_or_else(|d| panic!("{d:#?}"));
            let alpha0 = gcold_alpha(&v0, wind);
            let tag = format!("{draw} {name}");
            if !(lo..=hi).contains(&alpha0) {
                assert_eq!(
                    s.report().status,
                    runtime::ReportStatus::Infeasible,
                    "{tag}"
                );
                let d = s
                    .diagnostics
                    .iter()
                    .find(|d| d.code == "E0601")
                    .unwrap_or_else(|| panic!("{tag}: {:#?}", s.diagnostics));
                let span = d.primary.span;
                let text = &source[span.start as usize..span.end as usize];
                assert!(text.starts_with("angle_of_attack in"), "{tag}: {text}");
                let v = s
                    .checks
                    .violated
                    .iter()
                    .find(|v| m.constraints[v.constraint].span == span)
                    .expect("the α bound among the violated constraints");
                assert_eq!(v.nodes.first(), Some(&0), "{tag}");
                if v.worst_node == 0 {
                    assert!(
                        (v.worst - (alpha0 - hi)).abs() < 1e-9,
                        "{tag}: {} against {}",
                        v.worst,
                        alpha0 - hi
                    );
                }
                summary.push(format!(
                    "{tag}: infeasible, α(0) {:.2}°",
                    alpha0.to_degrees()
                ));
                continue;
            }
            assert!(common::assert_honest_successive(&s, 1e-5), "{tag} optimal");
            let last = s.nodes - 1;
            let (r_f, v_f) = (
                s.state("r", last).expect("r"),
                s.state("v", last).expect("v"),
            );
            assert!(
                r_f.iter().chain(v_f).all(|c| c.abs() < 1e-6),
                "{tag}: {r_f:?} {v_f:?}"
            );
            for k in 0..s.nodes {
                let (r, v, u) = (
                    s.state("r", k).expect("r"),
                    s.state("v", k).expect("v"),
                    s.control("u", k).expect("u"),
                );
                let pull = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                assert!(pull <= 2.0 * G + 1e-6, "{tag} node {k}: pull {pull}");
                let alpha = gcold_alpha(v, wind);
                assert!(
                    (lo - 1e-6..=hi + 1e-6).contains(&alpha),
                    "{tag} node {k}: α {}°",
                    alpha.to_degrees()
                );
                if wind > 0.0 {
                    assert!(
                        r[2] >= r[0].hypot(r[1]) - 1e-6,
                        "{tag} node {k}: outside the cone"
                    );
                }
            }
            let flown = propagate_foh(&m, &s);
            let miss = (flown[0].powi(2) + flown[1].powi(2) + flown[2].powi(2)).sqrt();
            assert!(miss < 1.0, "{tag}: flown open loop, lands {miss} m off");
            summary.push(format!(
                "{tag}: optimal, tf {:.3} s, effort {:.3} m/s, {} iterations, RK4 miss {miss:.1e} m, {:.0} ms",
                s.tf,
                s.objective[0],
                s.iterations.outer,
                s.timing.total
            ));
        }
    }
    eprintln!("{}", summary.join("\n"));
}
