//! FOH discretization of the 14-state 6-DoF rigid body of Szmuk & Açıkmeşe 2018 (states m, r,
//! v, q, ω; body-frame thrust), K = 50 nodes, 10 RK4 substeps per interval: the per-iteration
//! discretization cost of an SCvx loop. The tape is built here with `TapeBuilder` (the same
//! dynamics the compiler lowers from the prelude's `rigid_body`).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use runtime::foh::{Discretizer, FohSettings, Hold};
use runtime::tape::{DynamicsTape, Slot, TapeBuilder};

fn cross(b: &mut TapeBuilder, x: [Slot; 3], y: [Slot; 3]) -> [Slot; 3] {
    [(1, 2), (2, 0), (0, 1)].map(|(i, j)| {
        let p = b.mul(x[i], y[j]);
        let q = b.mul(x[j], y[i]);
        b.sub(p, q)
    })
}

fn constant_mat_vec(b: &mut TapeBuilder, m: [[f64; 3]; 3], v: [Slot; 3]) -> [Slot; 3] {
    m.map(|row| {
        let terms = [0, 1, 2].map(|j| {
            let c = b.constant(row[j]);
            b.mul(c, v[j])
        });
        b.sum(&terms)
    })
}

/// ṁ = −α‖T‖, ṙ = v, v̇ = C(q) T / m + g, q̇ = ½ Ω(ω) q, ω̇ = J⁻¹ (r_T × T − ω × J ω).
fn rigid_body() -> DynamicsTape {
    let mut b = TapeBuilder::new(14, 3, 0);
    let m = b.state(0);
    let v = [4, 5, 6].map(|i| b.state(i));
    let [qw, qx, qy, qz] = [7, 8, 9, 10].map(|i| b.state(i));
    let w = [11, 12, 13].map(|i| b.state(i));
    let t = [0, 1, 2].map(|i| b.control(i));
    let alpha = b.constant(0.01);
    let squares = t.map(|c| b.mul(c, c));
    let s = b.sum(&squares);
    let thrust = b.sqrt(s);
    let mdot = b.mul(alpha, thrust);
    let mdot = b.neg(mdot);
    // DCM body → inertial, scalar-first quaternion.
    let two = b.constant(2.0);
    let one = b.one();
    let mut entry = |a: Slot, c: Slot, e: Slot, f: Slot, plus: bool| {
        let p = b.mul(a, c);
        let q = b.mul(e, f);
        let s = if plus { b.add(p, q) } else { b.sub(p, q) };
        b.mul(two, s)
    };
    let c01 = entry(qx, qy, qw, qz, false);
    let c02 = entry(qx, qz, qw, qy, true);
    let c10 = entry(qx, qy, qw, qz, true);
    let c12 = entry(qy, qz, qw, qx, false);
    let c20 = entry(qx, qz, qw, qy, false);
    let c21 = entry(qy, qz, qw, qx, true);
    let c11h = entry(qx, qx, qz, qz, true);
    let c00h = entry(qy, qy, qz, qz, true);
    let c22h = entry(qx, qx, qy, qy, true);
    let (c00, c11, c22) = (b.sub(one, c00h), b.sub(one, c11h), b.sub(one, c22h));
    let dcm = [[c00, c01, c02], [c10, c11, c12], [c20, c21, c22]];
    let g = [-1.0, 0.0, 0.0];
    let vdot = [0, 1, 2].map(|i| {
        let terms = [0, 1, 2].map(|j| b.mul(dcm[i][j], t[j]));
        let s = b.sum(&terms);
        let a = b.div(s, m);
        let gi = b.constant(g[i]);
        b.add(a, gi)
    });
    let half = b.constant(0.5);
    let zero = b.zero();
    let (nwx, nwy, nwz) = (b.neg(w[0]), b.neg(w[1]), b.neg(w[2]));
    let omega = [
        [zero, nwx, nwy, nwz],
        [w[0], zero, w[2], nwy],
        [w[1], nwz, zero, w[0]],
        [w[2], w[1], nwx, zero],
    ];
    let q = [qw, qx, qy, qz];
    let qdot = omega.map(|row| {
        let terms = [0, 1, 2, 3].map(|j| b.mul(row[j], q[j]));
        let s = b.sum(&terms);
        b.mul(half, s)
    });
    let j = [[0.02, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.01]];
    let j_inv = [[50.0, 0.0, 0.0], [0.0, 50.0, 0.0], [0.0, 0.0, 100.0]];
    let r_t = [-0.01, 0.0, 0.0].map(|c| b.constant(c));
    let torque = cross(&mut b, r_t, t);
    let jw = constant_mat_vec(&mut b, j, w);
    let gyro = cross(&mut b, w, jw);
    let net = [0, 1, 2].map(|i| b.sub(torque[i], gyro[i]));
    let wdot = constant_mat_vec(&mut b, j_inv, net);
    let mut f = vec![mdot, v[0], v[1], v[2]];
    f.extend(vdot);
    f.extend(qdot);
    f.extend(wdot);
    b.dynamics(&f).expect("rigid body tape")
}

const NODES: usize = 50;

/// A smooth reference: descending, slowly rolling, thrust near 3 along body x.
fn reference() -> (Vec<f64>, Vec<f64>) {
    let mut x = Vec::with_capacity(NODES * 14);
    let mut u = Vec::with_capacity(NODES * 3);
    for k in 0..NODES {
        let s = k as f64 / (NODES - 1) as f64;
        let angle = 0.3 * s;
        x.push(2.0 - 0.2 * s);
        x.extend([4.0 * (1.0 - s), 4.0 * (1.0 - s), 0.0]);
        x.extend([-1.0 - s, -4.0 * (1.0 - s), 0.0]);
        x.extend([(angle / 2.0).cos(), 0.0, 0.0, (angle / 2.0).sin()]);
        x.extend([0.0, 0.0, 0.1]);
        u.extend([3.0 - s, 0.2 * s, -0.1]);
    }
    (x, u)
}

fn bench(c: &mut Criterion) {
    let tape = rigid_body();
    let (x, u) = reference();
    let sigma = 3.0;
    for (name, hold) in [("foh", Hold::FirstOrder), ("zoh", Hold::ZeroOrder)] {
        let settings = FohSettings {
            hold,
            ..FohSettings::default()
        };
        let mut disc = Discretizer::new(&tape, NODES, settings).expect("discretizer");
        c.bench_function(&format!("rigid_body_14_states_K50_rk4x10_{name}"), |bn| {
            bn.iter(|| {
                let r = disc
                    .discretize(black_box(&x), black_box(&u), black_box(sigma), &[])
                    .expect("discretize");
                black_box(r.z(0)[0])
            })
        });
    }
    let mut disc = Discretizer::new(&tape, NODES, FohSettings::default()).expect("discretizer");
    c.bench_function("rigid_body_14_states_K50_rk4x10_propagate", |bn| {
        bn.iter(|| {
            let r = disc
                .propagate(black_box(&x), black_box(&u), black_box(sigma), &[])
                .expect("propagate");
            black_box(r[0])
        })
    });
    // The machine may be shared: also report CPU time of this thread per discretization.
    let mut disc = Discretizer::new(&tape, NODES, FohSettings::default()).expect("discretizer");
    if let Some(start) = thread_cpu_seconds() {
        let runs = 300;
        for _ in 0..runs {
            black_box(disc.discretize(&x, &u, sigma, &[]).is_ok());
        }
        if let Some(end) = thread_cpu_seconds() {
            println!(
                "foh: {:.3} ms CPU per discretization (mean of {runs}, 10 ms tick resolution)",
                (end - start) * 1e3 / runs as f64
            );
        }
    }
    let mut work = vec![0.0; tape.tape().work_len()];
    if let Some(start) = thread_cpu_seconds() {
        let evals = 500_000;
        for k in 0..evals {
            let i = k % NODES;
            tape.tape().eval_slots(
                black_box(&x[14 * i..14 * i + 14]),
                &u[3 * i..3 * i + 3],
                &[],
                0.0,
                &mut work,
            );
            black_box(work[0]);
        }
        if let Some(end) = thread_cpu_seconds() {
            println!(
                "tape: {:.3} µs CPU per evaluation of f, A, B (mean of {evals})",
                (end - start) * 1e6 / evals as f64
            );
        }
    }
    println!(
        "rigid body tape: {} ops, A nonzeros {}, B nonzeros {}",
        tape.tape().ops().len(),
        tape.a_sparsity().iter().filter(|&&b| b).count(),
        tape.b_sparsity().iter().filter(|&&b| b).count()
    );
}

/// User + system CPU time of the calling thread from /proc (Linux; `None` elsewhere).
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the parenthesized command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

criterion_group!(benches, bench);
criterion_main!(benches);
