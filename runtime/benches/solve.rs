//! A mid-size random SOCP (shaped like a discretized descent: equality "dynamics" rows, boxes,
//! one small second-order cone per node): a fresh `Solver::new` + solve against
//! `Solver::update` + re-solve on the same structure with new b and q (what a tf search or a
//! lexicographic stage does). Run with `cargo bench -p descent-runtime --bench solve`.

use criterion::{criterion_group, criterion_main, Criterion};
use runtime::{
    Cone, ConeProgram, CscMatrix, RowOrigin, RowTag, Settings, Solver, Status, TripletBuilder,
};

/// Deterministic LCG so the bench needs no extra dependency.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

/// `nodes` nodes of 6 variables (3 in a cone with its own head t), `eq_per_node` random sparse
/// equality rows per node linking it to the next, boxes |x| ≤ 10. Feasible by construction
/// (b_eq = A_eq x₀), bounded by the boxes and the positive cost on t. `seed` changes x₀ and q
/// only, so all programs of one `nodes` share a structure.
fn program(nodes: usize, eq_per_node: usize, seed: u64) -> ConeProgram {
    let nx = 6 * nodes;
    let n = nx + nodes; // + one cone head per node
    let mut structure = Lcg(7);
    let mut values = Lcg(seed);
    let x0: Vec<f64> = (0..nx).map(|_| 2.0 * values.next() - 1.0).collect();
    let mut a = TripletBuilder::new(0, n);
    let mut b = Vec::new();
    let mut origin = Vec::new();
    let mut row = 0;
    // Equalities: each row touches 6 variables of nodes k and k+1.
    for k in 0..nodes.saturating_sub(1) {
        for _ in 0..eq_per_node {
            let mut cols: Vec<usize> = (0..6).map(|_| 6 * k + structure.below(12)).collect();
            cols.sort_unstable();
            cols.dedup();
            let mut lhs = 0.0;
            for &j in &cols {
                let v = 2.0 * structure.next() - 1.0;
                a.push(row, j, v);
                lhs += v * x0[j];
            }
            b.push(lhs);
            origin.push(RowOrigin {
                tag: RowTag::Constraint(0),
                node: k as u32,
            });
            row += 1;
        }
    }
    let n_eq = row;
    // Boxes.
    for j in 0..nx {
        for sign in [1.0, -1.0] {
            a.push(row, j, sign);
            b.push(10.0);
            origin.push(RowOrigin {
                tag: RowTag::Constraint(1),
                node: (j / 6) as u32,
            });
            row += 1;
        }
    }
    let n_box = row - n_eq;
    // Cones: (t_k, x_{6k}, x_{6k+1}, x_{6k+2}).
    for k in 0..nodes {
        a.push(row, nx + k, -1.0);
        for i in 0..3 {
            a.push(row + 1 + i, 6 * k + i, -1.0);
        }
        b.extend([0.0; 4]);
        origin.extend(
            [RowOrigin {
                tag: RowTag::Constraint(2),
                node: k as u32,
            }; 4],
        );
        row += 4;
    }
    a.resize(row, n);
    let (a, _) = a.build().expect("in range");
    let mut q: Vec<f64> = (0..nx).map(|_| values.next() - 0.5).collect();
    q.extend(std::iter::repeat_n(1.0, nodes));
    let mut cones = vec![Cone::Zero(n_eq), Cone::Nonnegative(n_box)];
    cones.extend(std::iter::repeat_n(Cone::SecondOrder(4), nodes));
    ConeProgram {
        n,
        p: CscMatrix::zeros(n, n),
        q,
        a,
        b,
        cones,
        row_origin: origin,
    }
}

fn bench(c: &mut Criterion) {
    let settings = Settings::default();
    let p1 = program(100, 3, 1);
    let p2 = program(100, 3, 2);
    // Sanity outside the timing: both solve, and update + solve agrees with a fresh solve.
    let mut s = Solver::new(&p1, &settings).expect("valid program");
    assert_eq!(s.solve().status, Status::Optimal);
    s.update(&p2).expect("same structure");
    let updated = s.solve();
    let fresh = Solver::new(&p2, &settings).expect("valid program").solve();
    assert_eq!(updated.status, Status::Optimal);
    assert!((updated.objective - fresh.objective).abs() < 1e-6 * fresh.objective.abs().max(1.0));

    let mut group = c.benchmark_group(format!("socp_n{}_m{}", p1.n, p1.a.m));
    group.sample_size(20);
    group.bench_function("new+solve", |bch| {
        bch.iter(|| {
            let mut s = Solver::new(&p2, &settings).expect("valid program");
            s.solve().objective
        })
    });
    group.bench_function("update+solve", |bch| {
        let mut s = Solver::new(&p1, &settings).expect("valid program");
        let mut flip = false;
        bch.iter(|| {
            flip = !flip;
            s.update(if flip { &p2 } else { &p1 })
                .expect("same structure");
            s.solve().objective
        })
    });
    // What update saves: setup (copy, equilibration, symbolic KKT factorization) vs. update.
    group.bench_function("new only", |bch| {
        bch.iter(|| Solver::new(&p2, &settings).expect("valid program").n())
    });
    group.bench_function("update only", |bch| {
        let mut s = Solver::new(&p1, &settings).expect("valid program");
        let mut flip = false;
        bch.iter(|| {
            flip = !flip;
            s.update(if flip { &p2 } else { &p1 })
                .expect("same structure");
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
