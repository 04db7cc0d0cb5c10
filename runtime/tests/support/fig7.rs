//! A Fig.-7-sized powered-descent SOCP built by hand (no compiler: runtime cannot depend on
//! it), shared by the sensitivity tests and the sensitivity bench.
#![allow(dead_code)]
// Component loops over small vectors read as the math does.
#![allow(clippy::needless_range_loop)]

use runtime::{Cone, ConeProgram, CscMatrix, RowOrigin, TripletBuilder};

/// Açıkmeşe & Ploen (2007) Fig. 7 as a lossless SOCP at fixed tf = 78 s, 61 nodes (the
/// thesis's Table 7.3 parameters enter here): r, v, z = ln m, u = T/m, σ per node; FOH
/// double-integrator dynamics, ‖u‖ ≤ σ, first-order Taylor thrust bounds around
/// z₀(t) = ln(m_wet − αρ₂t), mass bounds, 4° glide slope, dry-mass floor; maximize z_N.
/// About 670 variables and 1 100 rows.
#[derive(Clone, Copy)]
pub struct Descent {
    pub r0: [f64; 3],
    pub v0: [f64; 3],
    pub m_wet: f64,
    pub rho1: f64,
    pub rho2: f64,
    pub glide_deg: f64,
    /// The glide-slope cones (every node, the last one at its apex).
    pub glide_slope: bool,
    /// The bounds z₀(t) ≤ z ≤ ln(m_wet − αρ₁t).
    pub mass_bounds: bool,
}

pub const NODES: usize = 61;
pub const TF: f64 = 78.0;
pub const NV: usize = 11;
pub const M_DRY: f64 = 1505.0;
pub const ALPHA: f64 = 5.086e-4;
pub const G: f64 = 3.7114;

pub fn var(k: usize, f: usize) -> usize {
    NV * k + f
}

// Fields: r 0..3, v 3..6, z 6, u 7..10, σ 10.
pub const R: usize = 0;
pub const V: usize = 3;
pub const Z: usize = 6;
pub const U: usize = 7;
pub const S: usize = 10;

pub fn descent(p: &Descent) -> ConeProgram {
    let n = NV * NODES;
    let dt = TF / (NODES - 1) as f64;
    let grav = [0.0, 0.0, -G];
    let mut a = TripletBuilder::new(0, n);
    let mut b = Vec::new();
    let mut cones = Vec::new();
    let mut row = 0;
    // Equalities: dynamics, initial and final conditions.
    for k in 0..NODES - 1 {
        for i in 0..3 {
            // r_{k+1} − r_k − Δt v_k − Δt²(u_k/3 + u_{k+1}/6) = ½Δt² g
            a.push(row, var(k + 1, R + i), 1.0);
            a.push(row, var(k, R + i), -1.0);
            a.push(row, var(k, V + i), -dt);
            a.push(row, var(k, U + i), -dt * dt / 3.0);
            a.push(row, var(k + 1, U + i), -dt * dt / 6.0);
            b.push(0.5 * dt * dt * grav[i]);
            row += 1;
            // v_{k+1} − v_k − Δt(u_k + u_{k+1})/2 = Δt g
            a.push(row, var(k + 1, V + i), 1.0);
            a.push(row, var(k, V + i), -1.0);
            a.push(row, var(k, U + i), -0.5 * dt);
            a.push(row, var(k + 1, U + i), -0.5 * dt);
            b.push(dt * grav[i]);
            row += 1;
        }
        // z_{k+1} − z_k + αΔt(σ_k + σ_{k+1})/2 = 0
        a.push(row, var(k + 1, Z), 1.0);
        a.push(row, var(k, Z), -1.0);
        a.push(row, var(k, S), 0.5 * ALPHA * dt);
        a.push(row, var(k + 1, S), 0.5 * ALPHA * dt);
        b.push(0.0);
        row += 1;
    }
    for i in 0..3 {
        a.push(row, var(0, R + i), 1.0);
        b.push(p.r0[i]);
        row += 1;
        a.push(row, var(0, V + i), 1.0);
        b.push(p.v0[i]);
        row += 1;
        a.push(row, var(NODES - 1, R + i), 1.0);
        b.push(0.0);
        row += 1;
        a.push(row, var(NODES - 1, V + i), 1.0);
        b.push(0.0);
        row += 1;
    }
    a.push(row, var(0, Z), 1.0);
    b.push(p.m_wet.ln());
    row += 1;
    cones.push(Cone::Zero(row));
    // Inequalities.
    let start = row;
    for k in 0..NODES {
        let t = k as f64 * dt;
        let z0 = (p.m_wet - ALPHA * p.rho2 * t).ln();
        let (mu1, mu2) = (p.rho1 * (-z0).exp(), p.rho2 * (-z0).exp());
        // σ ≥ μ₁(1 − (z − z₀)):  −μ₁z − σ ≤ −μ₁(1 + z₀)
        a.push(row, var(k, Z), -mu1);
        a.push(row, var(k, S), -1.0);
        b.push(-mu1 * (1.0 + z0));
        row += 1;
        // σ ≤ μ₂(1 − (z − z₀)):  μ₂z + σ ≤ μ₂(1 + z₀)
        a.push(row, var(k, Z), mu2);
        a.push(row, var(k, S), 1.0);
        b.push(mu2 * (1.0 + z0));
        row += 1;
        // z₀(t) ≤ z ≤ ln(m_wet − αρ₁t), after t = 0 (where z is fixed: bounds there would
        // be active beside the initial condition, making the duals non-unique).
        if k == 0 || !p.mass_bounds {
            continue;
        }
        a.push(row, var(k, Z), -1.0);
        b.push(-z0);
        row += 1;
        a.push(row, var(k, Z), 1.0);
        b.push((p.m_wet - ALPHA * p.rho1 * t).ln());
        row += 1;
    }
    a.push(row, var(NODES - 1, Z), -1.0);
    b.push(-M_DRY.ln());
    row += 1;
    cones.push(Cone::Nonnegative(row - start));
    let cot = 1.0 / p.glide_deg.to_radians().tan();
    for k in 0..NODES {
        // (σ, u) ∈ SOC
        a.push(row, var(k, S), -1.0);
        for i in 0..3 {
            a.push(row + 1 + i, var(k, U + i), -1.0);
        }
        b.extend([0.0; 4]);
        row += 4;
        cones.push(Cone::SecondOrder(4));
        // (cot γ · r_z, r_x, r_y) ∈ SOC
        if !p.glide_slope {
            continue;
        }
        a.push(row, var(k, R + 2), -cot);
        a.push(row + 1, var(k, R), -1.0);
        a.push(row + 2, var(k, R + 1), -1.0);
        b.extend([0.0; 3]);
        row += 3;
        cones.push(Cone::SecondOrder(3));
    }
    a.resize(row, n);
    let mut q = vec![0.0; n];
    q[var(NODES - 1, Z)] = -1.0;
    ConeProgram {
        n,
        p: CscMatrix::zeros(n, n),
        q,
        a: a.build().unwrap().0,
        b,
        cones,
        row_origin: vec![
            RowOrigin {
                tag: runtime::RowTag::Constraint(0),
                node: RowOrigin::NO_NODE
            };
            row
        ],
    }
}

pub const FIG7: Descent = Descent {
    r0: [2000.0, 0.0, 1500.0],
    v0: [100.0, 0.0, -75.0],
    m_wet: 1905.0,
    rho1: 4971.8,
    rho2: 13258.2,
    glide_deg: 4.0,
    glide_slope: true,
    mass_bounds: true,
};
