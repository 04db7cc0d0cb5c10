//! Summary statistics on synthetic records with known answers (refs/closed-loop.md):
//! circular-normal CEP50 = 1.1774 σ and R99 = 3.0349 σ, the 99 % ellipse of a known
//! covariance, percentiles and fuel margin of a known set, the zero-failure statement.
#![cfg(feature = "closed-loop")]

use runtime::campaign::*;

fn normal() -> Distribution {
    DistSpec::normal(Quantity::Absolute(vec![0.0]), Quantity::Absolute(vec![1.0]))
        .resolve(&[0.0, 0.0])
        .unwrap()
}

fn records_of(points: impl Iterator<Item = [f64; 2]>) -> Vec<Record> {
    points
        .enumerate()
        .map(|(i, p)| {
            let mut r = Record::new("optimal", true);
            r.run = i as u64;
            r.seed = 5;
            r.miss = Some(Miss::horizontal(p[0], p[1]));
            r
        })
        .collect()
}

/// n = 10⁵ circular-normal misses of σ = 3 m. Sampling standard deviation of a quantile
/// estimate: √(p(1 − p)/n)/f(x_p) with the Rayleigh density f(x) = (x/σ²) e^(−x²/2σ²):
/// 0.0057 m at the median (x = 3.532 m), 0.031 m at p99 (x = 9.105 m). Tolerance: 4 of them.
#[test]
fn circular_normal_cep_and_r99() {
    let sigma = 3.0;
    let n = 100_000u64;
    let d = normal();
    let recs = records_of((0..n).map(|i| {
        let z = d.sample(&mut Stream::new(2024, i, Purpose::named("miss")));
        [sigma * z[0], sigma * z[1]]
    }));
    let s = Summary::compute(&Manifest::new("Circle", "h", 5, n), &recs);
    let miss = s.miss.unwrap();
    let f = |x: f64| x / (sigma * sigma) * (-x * x / (2.0 * sigma * sigma)).exp();
    let se = |p: f64, x: f64| (p * (1.0 - p) / n as f64).sqrt() / f(x);
    let (cep, r99) = (1.1774 * sigma, 3.0349 * sigma);
    assert!(
        (miss.cep50 - cep).abs() < 4.0 * se(0.5, cep),
        "CEP50 {} vs {cep}",
        miss.cep50
    );
    assert!(
        (miss.radial.p99 - r99).abs() < 4.0 * se(0.99, r99),
        "p99 {} vs {r99}",
        miss.radial.p99
    );
    // Mean radial miss of a Rayleigh: σ√(π/2), its standard error σ√((4 − π)/2)/√n.
    let mean = sigma * (std::f64::consts::PI / 2.0).sqrt();
    let se_mean = sigma * ((4.0 - std::f64::consts::PI) / 2.0).sqrt() / (n as f64).sqrt();
    assert!((miss.radial.mean - mean).abs() < 4.0 * se_mean);
    // The 99 % ellipse of a circular normal is a circle of radius R99, holding 99 %
    // (binomial standard error √(0.99·0.01/n) = 0.0003).
    let e = miss.ellipse_99.unwrap();
    assert!((e.semi_major / r99 - 1.0).abs() < 0.01 && (e.semi_minor / r99 - 1.0).abs() < 0.01);
    assert!((miss.inside_99.unwrap() - 0.99).abs() < 4.0 * 0.000_315);
    let e3 = miss.ellipse_3sigma.unwrap();
    assert!((e3.semi_major / (3.0 * sigma) - 1.0).abs() < 0.01);
    assert!((e3.probability - 0.988_891).abs() < 1e-6);
}

/// Touchdown errors of mean (1, −2) m and covariance R(30°) diag(16, 4) R(30°)ᵀ m²: the 99 %
/// ellipse has semi-axes 3.0349·(4, 2) m and its major axis at 30°. Sampling errors at
/// n = 10⁵: eigenvalues ≈ √(2/n) relative (0.45 %, so 0.22 % on a semi-axis); the axis angle
/// √(λ₁λ₂/n)/(λ₁ − λ₂) = 0.0021 rad (0.12°). Tolerances 1 % and 0.6°.
#[test]
fn ellipse_of_a_known_covariance() {
    let n = 100_000u64;
    let d = normal();
    let t = 30f64.to_radians();
    let recs = records_of((0..n).map(|i| {
        let z = d.sample(&mut Stream::new(99, i, Purpose::RUN));
        let (u, v) = (4.0 * z[0], 2.0 * z[1]);
        [
            1.0 + t.cos() * u - t.sin() * v,
            -2.0 + t.sin() * u + t.cos() * v,
        ]
    }));
    let s = Summary::compute(&Manifest::new("Ellipse", "h", 5, n), &recs);
    let miss = s.miss.unwrap();
    let c = miss.covariance.unwrap();
    let exact = [
        [
            16.0 * t.cos().powi(2) + 4.0 * t.sin().powi(2),
            12.0 * t.sin() * t.cos(),
        ],
        [
            12.0 * t.sin() * t.cos(),
            16.0 * t.sin().powi(2) + 4.0 * t.cos().powi(2),
        ],
    ];
    for i in 0..2 {
        for j in 0..2 {
            assert!((c[i][j] - exact[i][j]).abs() < 0.02 * 16.0, "{c:?}");
        }
    }
    assert!((miss.mean[0] - 1.0).abs() < 0.05 && (miss.mean[1] + 2.0).abs() < 0.05);
    let e = miss.ellipse_99.unwrap();
    assert!((e.semi_major / (3.0349 * 4.0) - 1.0).abs() < 0.01, "{e:?}");
    assert!((e.semi_minor / (3.0349 * 2.0) - 1.0).abs() < 0.01, "{e:?}");
    assert!((e.orientation_deg - 30.0).abs() < 0.6, "{e:?}");
    assert!((miss.inside_99.unwrap() - 0.99).abs() < 4.0 * 0.000_315);
}

/// Fuel 1, 2, …, 100 kg against a 100.5 kg tank: p50 = 50.5, p99 = 99.01 (definition 7:
/// h = 99·0.99 = 98.01), margin 1.49 kg, no run over it; against 99.5 kg: margin 0.49 kg at
/// p99 and one run (100 kg) over; against 98 kg: margin −1.01 kg, two over (99 and 100 kg).
#[test]
fn fuel_percentiles_and_margin_of_a_known_set() {
    let recs: Vec<Record> = (1..=100)
        .map(|i| {
            let mut r = Record::new("optimal", true);
            r.run = 100 - i as u64; // out of order on purpose
            r.fuel = Some(i as f64);
            r
        })
        .collect();
    let mut m = Manifest::new("Fuel", "h", 0, 100);
    m.summary.fuel_capacity = Some(100.5);
    let f = Summary::compute(&m, &recs).fuel.unwrap();
    assert_eq!(f.used.p50, 50.5);
    assert!((f.used.p99 - 99.01).abs() < 1e-12);
    assert!((f.margin_at_p99.unwrap() - 1.49).abs() < 1e-12);
    assert_eq!(f.over_capacity, Some(0));
    assert_eq!((f.used.min, f.used.max, f.used.mean), (1.0, 100.0, 50.5));
    // σ of 1..=100 (n − 1): √(100·101/12) = 29.011.
    assert!((f.used.sd.unwrap() - (100.0f64 * 101.0 / 12.0).sqrt()).abs() < 1e-12);
    m.summary.fuel_capacity = Some(99.5);
    let f = Summary::compute(&m, &recs).fuel.unwrap();
    assert_eq!(f.over_capacity, Some(1));
    assert!((f.margin_at_p99.unwrap() - 0.49).abs() < 1e-12);
    m.summary.fuel_capacity = Some(98.0);
    let f = Summary::compute(&m, &recs).fuel.unwrap();
    assert_eq!(f.over_capacity, Some(2));
    assert!((f.margin_at_p99.unwrap() + 1.01).abs() < 1e-12);
}

#[test]
fn zero_failure_statement() {
    let all_good = |n: u64| -> Vec<Record> {
        (0..n)
            .map(|i| {
                let mut r = Record::new("optimal", true);
                r.run = i;
                r
            })
            .collect()
    };
    let s = Summary::compute(&Manifest::new("Z", "h", 0, 230), &all_good(230)).success;
    assert_eq!((s.count, s.failures), (230, 0));
    assert_eq!(s.zero_failure_runs[0].runs, 230);
    assert!(s.zero_failure_runs[0].supported);
    assert_eq!(s.zero_failure_runs[1].runs, 852);
    assert!(!s.zero_failure_runs[1].supported);
    // (1 − 0.9)^(1/230) = 0.990040.
    assert!((s.lower_bound.unwrap() - 0.1f64.powf(1.0 / 230.0)).abs() < 1e-12);
    assert!(
        s.statement.contains("0 failures in 230 runs"),
        "{}",
        s.statement
    );
    let s = Summary::compute(&Manifest::new("Z", "h", 0, 229), &all_good(229)).success;
    assert!(!s.zero_failure_runs[0].supported);
    // One failure: no zero-failure claim, a Clopper–Pearson bound below the point estimate.
    let mut recs = all_good(500);
    recs[7].success = false;
    recs[7].status = "failed".into();
    let s = Summary::compute(&Manifest::new("Z", "h", 0, 500), &recs).success;
    assert_eq!(s.failures, 1);
    assert!(s.zero_failure_runs.iter().all(|t| !t.supported));
    assert!(s.lower_bound.unwrap() < 0.998);
}

#[test]
fn summary_bytes_are_stable_under_record_order() {
    let d = normal();
    let mut recs = records_of((0..1000).map(|i| {
        let z = d.sample(&mut Stream::new(1, i, Purpose::RUN));
        [z[0], z[1]]
    }));
    for (i, r) in recs.iter_mut().enumerate() {
        r.fuel = Some(390.0 + (i as f64 * 0.37).sin());
        r.margins.insert("glide".into(), (i as f64).cos());
    }
    let m = Manifest::new("Order", "h", 1, 1000);
    let a = Summary::compute(&m, &recs).to_json();
    recs.reverse();
    recs.swap(3, 500);
    let b = Summary::compute(&m, &recs).to_json();
    assert_eq!(a, b);
    // A shard's summary describes its own runs.
    let mut sm = m.clone();
    sm.shard = Shard::new(2, 4).unwrap();
    let part: Vec<Record> = recs
        .iter()
        .filter(|r| sm.run_range().contains(&r.run))
        .cloned()
        .collect();
    let s = Summary::compute(&sm, &part);
    assert_eq!((s.n, s.runs_planned, s.runs_missing), (250, 250, 0));
}
