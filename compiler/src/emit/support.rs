//! The mission-independent part of an emitted lossless crate's `src/lib.rs`: how generated
//! functions are evaluated at the lossless variables (probing), and the errors. Written into
//! every crate as is; what depends on the mission comes from [`super::lossless`].

/// Probing and the helpers the generated `impl LosslessMission` calls.
pub const PROBE: &str = r#"/// A generated function: writes its expression's entries at a point.
type Leaf = fn(&Point<'_>, &mut [f64]);

const fn var(slot: Slot, node: NodeSel) -> VarRef {
    VarRef { slot, node }
}

/// The current, first and last node's states and controls (with `σ` past the controls), all
/// zero but what a probe sets: where generated functions are evaluated for the seam.
struct Nodes {
    s: [[f64; N_X]; 3],
    c: [[f64; N_U + 1]; 3],
}

fn node_of(sel: NodeSel) -> usize {
    match sel {
        NodeSel::Current => 0,
        NodeSel::First => 1,
        NodeSel::Last => 2,
    }
}

impl Nodes {
    const ZERO: Nodes = Nodes {
        s: [[0.0; N_X]; 3],
        c: [[0.0; N_U + 1]; 3],
    };

    /// The model's entry that a lossless variable stands for (`u` in `T`'s place, `σ` past
    /// the controls: thrust-homogeneous functions read them so).
    fn entry(&mut self, v: VarRef) -> &mut f64 {
        let k = node_of(v.node);
        match v.slot {
            Slot::R(i) => &mut self.s[k][R + i as usize],
            Slot::V(i) => &mut self.s[k][V + i as usize],
            Slot::Z => &mut self.s[k][M],
            Slot::U(i) => &mut self.c[k][T + i as usize],
            Slot::Sigma => &mut self.c[k][SIGMA],
        }
    }

    /// `f` with the node `sel` as the current one (at time `t`, the first at 0, the last at
    /// `tf`), as `Env::lin(e, sel)` reads it.
    fn eval(&self, f: Leaf, sel: NodeSel, t: f64, tf: f64, p: &[f64], out: &mut [f64]) {
        let t_now = match sel {
            NodeSel::Current => t,
            NodeSel::First => 0.0,
            NodeSel::Last => tf,
        };
        let node = |k: usize, t: f64| Node {
            s: &self.s[k],
            c: &self.c[k],
            t,
        };
        let x = Point {
            now: node(node_of(sel), t_now),
            first: node(1, 0.0),
            last: node(2, tf),
            p,
            tf,
        };
        f(&x, out);
    }
}

/// The entries of an affine function as `Lin`s over the variables `vars[i]` of each entry:
/// the value at zero is the constant, the change at each variable's unit vector its
/// coefficient (the function is affine in them: exact up to rounding). `None` when a value is
/// not finite (a division by zero, say): the engine reports the constraint.
fn probe_lin(
    f: Leaf,
    vars: &[&[VarRef]],
    sel: NodeSel,
    t: f64,
    tf: f64,
    p: &[f64],
) -> Option<Vec<Lin>> {
    let n = vars.len();
    let mut nodes = Nodes::ZERO;
    let mut base = [0.0; MAX_ENTRIES];
    let mut probe = [0.0; MAX_ENTRIES];
    nodes.eval(f, sel, t, tf, p, &mut base[..n]);
    let mut out = Vec::with_capacity(n);
    for (i, vs) in vars.iter().enumerate() {
        let constant = base[i];
        if !constant.is_finite() {
            return None;
        }
        let mut terms = Vec::with_capacity(vs.len());
        for &v in vs.iter() {
            *nodes.entry(v) = 1.0;
            nodes.eval(f, sel, t, tf, p, &mut probe[..n]);
            *nodes.entry(v) = 0.0;
            let c = probe[i] - constant;
            if !c.is_finite() {
                return None;
            }
            terms.push((v, c));
        }
        out.push(Lin { terms, constant });
    }
    Some(out)
}

/// A scalar with no variable in it, at the node `sel` (a constant factor of a cone form).
fn probe_constant(f: Leaf, sel: NodeSel, t: f64, tf: f64, p: &[f64]) -> Option<f64> {
    let mut out = [0.0; 1];
    Nodes::ZERO.eval(f, sel, t, tf, p, &mut out);
    out[0].is_finite().then_some(out[0])
}

fn nonzero(k: f64) -> Option<f64> {
    (k != 0.0).then_some(k)
}

fn form_affine(l: Vec<Lin>) -> Form {
    Form::affine(l.into_iter().next().unwrap_or_default())
}

fn form_norm(l: Vec<Lin>) -> Form {
    Form {
        affine: Lin::default(),
        norms: vec![(1.0, l)],
    }
}

/// A parameter's entries at the inputs (no state, control or time in it).
fn at_inputs<const N: usize>(f: Leaf, p: &[f64]) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    Nodes::ZERO.eval(f, NodeSel::Current, 0.0, 0.0, p, &mut out);
    Some(out)
}

fn at_inputs_scalar(f: Leaf, p: &[f64]) -> Option<f64> {
    at_inputs::<1>(f, p).map(|x| x[0])
}

/// A final-mass goal's value with `initial(m) = m_wet`, `final(m) = m_final`, everything else
/// zero, at the last node.
fn at_final_mass(f: Leaf, m_wet: f64, m_final: f64, tf: f64, p: &[f64]) -> Option<f64> {
    let mut nodes = Nodes::ZERO;
    nodes.s[1][M] = m_wet;
    nodes.s[2][M] = m_final;
    let mut out = [0.0; 1];
    nodes.eval(f, NodeSel::Last, tf, tf, p, &mut out);
    Some(out[0])
}

/// The model's states and controls at every node (node-major, declaration order) from a
/// solve's physical variables: `m = e^z`, `T = u·m`.
fn trajectory(x: &[f64], nodes: usize) -> (Vec<f64>, Vec<f64>) {
    let mut states = vec![0.0; nodes * N_X];
    let mut controls = vec![0.0; nodes * N_U];
    for k in 0..nodes {
        let at = |i: usize| x.get(k * PER_NODE + i).copied().unwrap_or(f64::NAN);
        let m = at(6).exp();
        let s = &mut states[k * N_X..(k + 1) * N_X];
        for i in 0..3 {
            s[R + i] = at(i);
            s[V + i] = at(3 + i);
        }
        s[M] = m;
        let c = &mut controls[k * N_U..(k + 1) * N_U];
        for i in 0..3 {
            c[T + i] = at(7 + i) * m;
        }
    }
    (states, controls)
}

/// Stage `j`'s objective on a trajectory (at its last node; `None` past the stages).
fn objective_on(states: &[f64], controls: &[f64], nodes: usize, tf: f64, j: usize, p: &[f64]) -> Option<f64> {
    let f = OBJECTIVES.get(j)?;
    let last = nodes.checked_sub(1)?;
    let node = |k: usize, t: f64| Node {
        s: &states[k * N_X..(k + 1) * N_X],
        c: &controls[k * N_U..(k + 1) * N_U],
        t,
    };
    let x = Point {
        now: node(last, tf),
        first: node(0, 0.0),
        last: node(last, tf),
        p,
        tf,
    };
    let mut out = [0.0; 1];
    f(&x, &mut out);
    Some(out[0])
}

/// Stage `j`'s objective on a solve's physical variables, signed so that smaller is better.
fn signed_objective(x: &[f64], nodes: usize, tf: f64, j: usize, p: &[f64]) -> Option<f64> {
    let (s, c) = trajectory(x, nodes);
    let sign = match GOALS.get(j)?.sense {
        Sense::Minimize => 1.0,
        Sense::Maximize => -1.0,
    };
    objective_on(&s, &c, nodes, tf, j, p).map(|v| sign * v)
}

/// The solution of a solve's physical variables.
fn solution(x: &[f64], status: Status, nodes: usize, tf: f64, p: &[f64]) -> Solution {
    let (states, controls) = trajectory(x, nodes);
    let objective = (0..OBJECTIVES.len())
        .map(|j| objective_on(&states, &controls, nodes, tf, j, p).unwrap_or(f64::NAN))
        .collect();
    let final_mass = nodes
        .checked_sub(1)
        .and_then(|k| states.get(k * N_X + M))
        .copied()
        .unwrap_or(f64::NAN);
    Solution {
        status: ReportStatus::from(status),
        tf,
        nodes,
        objective,
        final_mass,
        t: (0..nodes).map(|k| node_time(k, nodes, tf)).collect(),
        x: states,
        u: controls,
        iterations: 0,
        solves: 0,
    }
}
"#;
