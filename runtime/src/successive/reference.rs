//! The generic parts of the initial SCvx reference, over any [`Dynamics`]: states on straight
//! lines between their end conditions, and controls that hover (zero the `der` of the
//! velocity-like states) along them.
//!
//! What needs the mission's expressions (which end conditions fix which states, the bounds of
//! a scalar control, the `guess { … }` block) is the caller's: the compiler evaluates them
//! from its IR (`compiler::successive::formulate::initial_reference`), an emitted solver runs
//! generated code; both then call these.

use super::super::dynamics::{Dynamics, Jacobians};
use crate::tape::VarLayout;

/// The end values of one state block: at the first node and at the last, where a condition
/// fixes it (`r = r0`) or bounds it (`m >= 1`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ends {
    pub initial: Option<Vec<f64>>,
    pub last: Option<Vec<f64>>,
}

/// States on straight lines, `nodes` nodes of `n_x` values: each state block goes from its
/// initial to its final value; a block with one end only is constant at it; a block with
/// neither is zero, or the identity quaternion `[1, 0, 0, 0]` if it has four components. An
/// end value of the wrong length counts as absent.
pub fn line_states(blocks: &[VarLayout], ends: &[Ends], n_x: usize, nodes: usize) -> Vec<f64> {
    let mut x = vec![0.0; nodes * n_x];
    for (i, block) in blocks.iter().enumerate() {
        let fits = |v: &Option<Vec<f64>>| v.clone().filter(|v| v.len() == block.len);
        let end = ends.get(i);
        let (a, b) = match (
            end.and_then(|e| fits(&e.initial)),
            end.and_then(|e| fits(&e.last)),
        ) {
            (Some(a), Some(b)) => (a, b),
            (Some(a), None) => (a.clone(), a),
            (None, Some(b)) => (b.clone(), b),
            (None, None) => {
                let mut z = vec![0.0; block.len];
                if block.len == 4 {
                    z[0] = 1.0;
                }
                (z.clone(), z)
            }
        };
        for k in 0..nodes {
            let s = k as f64 / nodes.saturating_sub(1).max(1) as f64;
            let at = k * n_x + block.offset;
            let Some(xk) = x.get_mut(at..at + block.len) else {
                continue;
            };
            for (c, v) in xk.iter_mut().enumerate() {
                *v = (1.0 - s) * a[c] + s * b[c];
            }
        }
    }
    x
}

/// Controls that zero the `der`s of `rows` (the velocity-like states; every state when empty)
/// at each node of `x` (`nodes` nodes, tf `tf`, params `p`): a few damped Gauss–Newton steps
/// from `1e-3` per component, node after node, each starting from the previous node's
/// controls. Returns the controls and, per control component, whether it acts on those rows
/// anywhere (a nonzero of `B`; the others keep their start).
pub fn hover<D: Dynamics>(
    dynamics: &mut D,
    rows: &[usize],
    p: &[f64],
    x: &[f64],
    nodes: usize,
    tf: f64,
) -> (Vec<f64>, Vec<bool>) {
    let (n, m) = (dynamics.n_x(), dynamics.n_u());
    let mut u = vec![0.0; nodes * m];
    let mut steered = vec![false; m];
    if m == 0 || x.len() < nodes * n {
        return (u, steered);
    }
    let all: Vec<usize> = (0..n).collect();
    let rows: Vec<usize> = if rows.is_empty() {
        all
    } else {
        rows.iter().copied().filter(|&r| r < n).collect()
    };
    // Where each structural nonzero of B goes in the dense n × m matrix.
    let b_at: Vec<usize> = dynamics
        .b_sparsity()
        .iter()
        .enumerate()
        .filter(|(_, &nz)| nz)
        .map(|(e, _)| e)
        .collect();
    let mut out = Jacobians::for_dynamics(dynamics);
    let mut b = vec![0.0; n * m];
    let mut uk = vec![1e-3; m];
    for k in 0..nodes {
        let t = tf * k as f64 / nodes.saturating_sub(1).max(1) as f64;
        let xk = &x[k * n..(k + 1) * n];
        for _ in 0..8 {
            dynamics.jacobians(xk, &uk, p, t, &mut out);
            b.fill(0.0);
            for (&e, &v) in b_at.iter().zip(&out.b) {
                b[e] = v;
            }
            let f = &out.f;
            for &r in &rows {
                for (i, acts) in steered.iter_mut().enumerate() {
                    *acts |= b[r * m + i] != 0.0;
                }
            }
            // (BᵀB + εI) δ = −Bᵀ f over the selected rows.
            let mut h = vec![0.0; m * m];
            let mut g = vec![0.0; m];
            for &r in &rows {
                for i in 0..m {
                    g[i] -= b[r * m + i] * f[r];
                    for j in 0..m {
                        h[i * m + j] += b[r * m + i] * b[r * m + j];
                    }
                }
            }
            let scale = (0..m).map(|i| h[i * m + i]).fold(0.0, f64::max).max(1e-300);
            for i in 0..m {
                h[i * m + i] += 1e-9 * scale;
            }
            let Some(delta) = solve_dense(&mut h, &mut g, m) else {
                break;
            };
            let mut step = 0.0f64;
            for i in 0..m {
                uk[i] += delta[i];
                step = step.max(delta[i].abs());
            }
            if !uk.iter().all(|v| v.is_finite()) {
                uk.fill(0.0);
                break;
            }
            if step <= 1e-12 * (1.0 + uk.iter().fold(0.0f64, |a, v| a.max(v.abs()))) {
                break;
            }
        }
        u[k * m..(k + 1) * m].copy_from_slice(&uk);
    }
    (u, steered)
}

/// Gaussian elimination with partial pivoting on an `n × n` row-major system; `None` when
/// singular or not finite.
fn solve_dense(a: &mut [f64], b: &mut [f64], n: usize) -> Option<Vec<f64>> {
    for col in 0..n {
        let piv =
            (col..n).max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))?;
        if a[piv * n + col].abs() < 1e-300 {
            return None;
        }
        if piv != col {
            for j in 0..n {
                a.swap(piv * n + j, col * n + j);
            }
            b.swap(piv, col);
        }
        for i in col + 1..n {
            let f = a[i * n + col] / a[col * n + col];
            for j in col..n {
                a[i * n + j] -= f * a[col * n + j];
            }
            b[i] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * x[j];
        }
        x[i] = s / a[i * n + i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(name: &str, offset: usize, len: usize) -> VarLayout {
        VarLayout {
            name: name.into(),
            offset,
            len,
        }
    }

    #[test]
    fn lines_interpolate_hold_and_default() {
        let blocks = [block("p", 0, 2), block("m", 2, 1), block("q", 3, 4)];
        let ends = [
            Ends {
                initial: Some(vec![0.0, 4.0]),
                last: Some(vec![2.0, 0.0]),
            },
            Ends {
                initial: None,
                last: Some(vec![3.0]),
            },
            Ends::default(),
        ];
        let x = line_states(&blocks, &ends, 7, 3);
        assert_eq!(&x[0..7], &[0.0, 4.0, 3.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(&x[7..14], &[1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(&x[14..21], &[2.0, 0.0, 3.0, 1.0, 0.0, 0.0, 0.0]);
    }

    /// `p' = v, v' = T/m − g, m' = −α T`: hovering is `T = g m`.
    #[derive(Clone)]
    struct Lander;

    impl Dynamics for Lander {
        fn n_x(&self) -> usize {
            3
        }
        fn n_u(&self) -> usize {
            1
        }
        fn n_p(&self) -> usize {
            1
        }
        fn time_varying(&self) -> bool {
            false
        }
        fn a_sparsity(&self) -> &[bool] {
            &[false, true, false, false, false, true, false, false, false]
        }
        fn b_sparsity(&self) -> &[bool] {
            &[false, true, true]
        }
        fn f(&mut self, x: &[f64], u: &[f64], p: &[f64], _t: f64, f: &mut [f64]) {
            f[0] = x[1];
            f[1] = u[0] / x[2] - p[0];
            f[2] = -0.01 * u[0];
        }
        fn jacobians(&mut self, x: &[f64], u: &[f64], p: &[f64], t: f64, out: &mut Jacobians) {
            self.f(x, u, p, t, &mut out.f);
            out.a[0] = 1.0;
            out.a[1] = -u[0] / (x[2] * x[2]);
            out.b[0] = 1.0 / x[2];
            out.b[1] = -0.01;
            out.f_t.fill(0.0);
        }
    }

    #[test]
    fn hover_holds_the_weight_at_every_node() {
        let nodes = 5;
        // Mass from 2 to 1, position and velocity arbitrary.
        let x: Vec<f64> = (0..nodes)
            .flat_map(|k| [10.0 - k as f64, -1.0, 2.0 - 0.25 * k as f64])
            .collect();
        let g = 3.71;
        let (u, steered) = hover(&mut Lander, &[1], &[g], &x, nodes, 4.0);
        assert_eq!(steered, vec![true]);
        for k in 0..nodes {
            let weight = g * x[3 * k + 2];
            assert!(
                (u[k] - weight).abs() <= 1e-9 * weight,
                "node {k}: {} vs {weight}",
                u[k]
            );
        }
        // Every row (the mass's too) in the least squares: no longer the weight.
        let (u_all, _) = hover(&mut Lander, &[], &[g], &x, nodes, 4.0);
        assert!((u_all[0] - g * 2.0).abs() > 1e-6);
    }
}
