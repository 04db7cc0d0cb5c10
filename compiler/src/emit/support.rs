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
            k: 0,
            all: Trajectory::EMPTY,
        };
        f(&x, out);
    }
}

#[allow(dead_code)] // not every mission's seam calls it
/// The entries of an affine function written into `out` (one function per entry) over the
/// variables `vars[i]` of each entry: the value at zero is the constant, the change at each
/// variable's unit vector its coefficient (the function is affine in them: exact up to
/// rounding). On the stack: nothing is allocated. `None` when a value is not finite (a
/// division by zero, say): the engine reports the constraint.
fn probe_lin(
    f: Leaf,
    vars: &[&[VarRef]],
    sel: NodeSel,
    t: f64,
    tf: f64,
    p: &[f64],
    out: &mut impl LinSink,
) -> Option<()> {
    let n = vars.len();
    let mut nodes = Nodes::ZERO;
    let mut base = [0.0; MAX_ENTRIES];
    let mut probe = [0.0; MAX_ENTRIES];
    nodes.eval(f, sel, t, tf, p, &mut base[..n]);
    for (i, vs) in vars.iter().enumerate() {
        let constant = base[i];
        if !constant.is_finite() {
            return None;
        }
        for &v in vs.iter() {
            *nodes.entry(v) = 1.0;
            nodes.eval(f, sel, t, tf, p, &mut probe[..n]);
            *nodes.entry(v) = 0.0;
            let c = probe[i] - constant;
            if !c.is_finite() {
                return None;
            }
            out.term(v, c);
        }
        out.end(constant);
    }
    Some(())
}

#[allow(dead_code)] // not every mission's seam calls it
/// A scalar with no variable in it, at the node `sel` (a constant factor of a cone form).
fn probe_constant(f: Leaf, sel: NodeSel, t: f64, tf: f64, p: &[f64]) -> Option<f64> {
    let mut out = [0.0; 1];
    Nodes::ZERO.eval(f, sel, t, tf, p, &mut out);
    out[0].is_finite().then_some(out[0])
}

#[allow(dead_code)] // not every mission's seam calls it
fn nonzero(k: f64) -> Option<f64> {
    (k != 0.0).then_some(k)
}

#[allow(dead_code)] // not every mission's seam calls it
/// A scalar affine function as a cone form's affine part (`Form::affine`): its terms appended
/// to `out`'s, its constant returned (the caller combines constants as `Form`'s algebra does).
fn form_affine(
    out: &mut FormBuf,
    f: Leaf,
    vars: &[&[VarRef]],
    sel: NodeSel,
    t: f64,
    tf: f64,
    p: &[f64],
) -> Option<f64> {
    let mut part = out.affine_part();
    probe_lin(f, vars, sel, t, tf, p, &mut part)?;
    Some(part.constant)
}

#[allow(dead_code)] // not every mission's seam calls it
/// The norm of an affine function's entries, weight 1, appended to `out` (its constant is 0).
fn form_norm(
    out: &mut FormBuf,
    f: Leaf,
    vars: &[&[VarRef]],
    sel: NodeSel,
    t: f64,
    tf: f64,
    p: &[f64],
) -> Option<f64> {
    out.norm(|args| probe_lin(f, vars, sel, t, tf, p, args))?;
    Some(0.0)
}

/// A parameter's entries at the inputs (no state, control or time in it).
fn at_inputs<const N: usize>(f: Leaf, p: &[f64]) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    Nodes::ZERO.eval(f, NodeSel::Current, 0.0, 0.0, p, &mut out);
    Some(out)
}

#[allow(dead_code)] // not every mission's seam calls it
fn at_inputs_scalar(f: Leaf, p: &[f64]) -> Option<f64> {
    at_inputs::<1>(f, p).map(|x| x[0])
}

#[allow(dead_code)] // not every mission's seam calls it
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

/// The model's states and controls of one node of a trajectory, in declaration order.
fn model_node(d: &NodeData, k: usize) -> ([f64; N_X], [f64; N_U]) {
    let mut s = [0.0; N_X];
    let mut c = [0.0; N_U];
    let r = d.r.get(k).copied().unwrap_or([f64::NAN; 3]);
    let v = d.v.get(k).copied().unwrap_or([f64::NAN; 3]);
    let thrust = d.thrust.get(k).copied().unwrap_or([f64::NAN; 3]);
    s[R..R + 3].copy_from_slice(&r);
    s[V..V + 3].copy_from_slice(&v);
    c[T..T + 3].copy_from_slice(&thrust);
    s[M] = d.m.get(k).copied().unwrap_or(f64::NAN);
    (s, c)
}

/// A generated function at the last node of a trajectory (`initial`/`final` at its ends).
fn on_trajectory(f: Leaf, d: &NodeData, tf: f64, p: &[f64]) -> Option<f64> {
    let last = d.t.len().checked_sub(1)?;
    let (s0, c0) = model_node(d, 0);
    let (s1, c1) = model_node(d, last);
    let first = Node {
        s: &s0,
        c: &c0,
        t: d.t[0],
    };
    let now = Node {
        s: &s1,
        c: &c1,
        t: d.t[last],
    };
    let mut out = [0.0; 1];
    f(
        &Point {
            now,
            first,
            last: now,
            p,
            tf,
            k: 0,
            all: Trajectory::EMPTY,
        },
        &mut out,
    );
    Some(out[0])
}
"#;

/// The counting global allocator of an emitted crate's `tests/alloc.rs` (lossless and
/// successive alike): every allocation and reallocation on the thread, counted in
/// `ALLOCATIONS`.
pub const COUNTING_ALLOCATOR: &str = r#"struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the count is a plain thread-local cell.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;
"#;
