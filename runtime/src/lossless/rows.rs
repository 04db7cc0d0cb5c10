//! The lossless lowering's emission engine: a mission's row templates and forms → one
//! fixed-structure `ConeProgram`, structure once, fill from inputs.
//!
//! Everything here is mission-independent; what depends on the mission comes through
//! [`LosslessMission`] (the seam: the compiler implements it by evaluating its IR, an emitted
//! solver crate by calling generated code, so that both fill the same program from the same
//! engine; ARCHITECTURE.md, "Emitted solvers").
//!
//! [`Structure::build_filled`] fixes everything that depends only on the mission and the node
//! count (dimensions, the sparsity pattern of A with explicit zeros, the cones, the row origins)
//! and gives its first fill; [`fill_into`] writes the values for one `tf`, one set of inputs and
//! one lexicographic stage into a program of that structure, so a re-solve is
//! `Solver::update` (values only). Both run the same emission code (`Emitter`) into a
//! [`ProgramBuilder`] (rows by cone class, each block scaled at every fill): the build fixes the
//! structure, a fill writes the same rows again and refills the program in place.
//!
//! The thrust bounds `ρ1 e^{−z} ≤ σ ≤ ρ2 e^{−z}` are written as an inner (restriction) or outer
//! (relaxation) approximation ([`Approximation`], values only), the lower bound as a
//! second-order cone or an exponential cone ([`LowerBound`], part of the structure).
//!
//! Variables, node-major: `[r(3), v(3), z, u(3), σ]` at every node, then auxiliary epigraph
//! variables. Variables are scaled (`x_phys = offset + scale · x`): positions by ‖r0‖,
//! velocities by ‖v0‖, `u` and `σ` by ρ2/m_wet, `z` shifted by ln m_wet; each cone block is
//! then divided by its largest coefficient.

use super::band::{outer_quadratic_weight, MassBand, Params};
use super::drive::NodeData;
use super::linear::{FormBuf, LinRef, Lins, NodeSel, Slot, VarRef};
use super::step::{in_window, node_time, Scheme, Step, Window};
use super::{Approximation, Request};
use crate::program::{BlockScale, ConeClass, ProgramBuilder, Replay, RowOrder, RowTag};
use crate::{ConeProgram, RowOrigin};

/// Variables per node: r(3), v(3), z, u(3), σ.
pub const PER_NODE: usize = 11;

pub fn slot_offset(s: Slot) -> usize {
    match s {
        Slot::R(i) => i as usize,
        Slot::V(i) => 3 + i as usize,
        Slot::Z => 6,
        Slot::U(i) => 7 + i as usize,
        Slot::Sigma => 10,
    }
}

/// `lhs rel rhs` of a constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relation {
    Eq,
    /// `<=` (and `<`, which is the same on a discretized problem)
    Le,
    /// `>=` (and `>`)
    Ge,
}

impl Relation {
    /// The relation with its sides swapped: `a <= b` is `b >= a`.
    pub fn flipped(self) -> Relation {
        match self {
            Relation::Eq => Relation::Eq,
            Relation::Le => Relation::Ge,
            Relation::Ge => Relation::Le,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    Minimize,
    Maximize,
}

/// What a user constraint item becomes in the lossless variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ItemKind {
    /// Affine in `r`, `v` (element-wise rows).
    Affine,
    /// A scalar convex (or concave ≥) constraint with norms: second-order cones.
    Conic,
    /// Positively homogeneous in `T`: divided by `m`, `T ↦ u`, `‖T‖ ↦ σ` (pointing, final
    /// thrust direction; Açıkmeşe, Carson & Blackmore 2013 Eq. 19). Rows as for `Affine`.
    ThrustHomogeneous,
    /// A bound on the mass: `z rel ln(bound)`.
    MassBound,
}

/// Where a constraint holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum At {
    /// `initial { … }`: at the first node only.
    Initial,
    /// `final { … }`: at the last node only.
    Final,
    /// `subject to { … }`: at every node inside the window (`during`, default 0%..100%).
    /// A constraint whose expressions use only `initial`/`final`/`integral`/`tf` holds once.
    Path(Window),
}

/// Which node's `z` a mass bound bounds (`final(m) >= …` inside a path constraint is the last).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MassNode {
    Initial,
    Final,
    Current,
}

/// One piece `lhs rel rhs` of a user constraint, as plain data: which rows it writes where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ItemTemplate {
    /// The user constraint it comes from (its row tag, [`RowTag::Constraint`]).
    pub constraint: usize,
    pub kind: ItemKind,
    pub rel: Relation,
    pub at: At,
    /// Holds once (built only from `initial`/`final`/`tf`), not at every node of the window.
    pub once: bool,
    /// Its forms depend on the node's time (`t`/`tau` appear): asked for at every node, else
    /// once per fill.
    pub time_dependent: bool,
    /// For a [`ItemKind::MassBound`]: the node it bounds.
    pub mass_node: MassNode,
}

/// What a lexicographic stage's objective is in the lossless variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalKind {
    /// `value = c0 + cf · final(m)`: monotone in `z_N`, optimized through `z_N` exactly (A&P 2007
    /// Eq. 41: maximize `z(tf)`).
    FinalMass,
    /// A convex (minimize) or concave (maximize) expression of `r`, `v` at the ends: epigraph.
    Conic,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GoalTemplate {
    pub kind: GoalKind,
    pub sense: Sense,
}

/// The point-mass states' indices in the mission's model (the dynamics rows' tags).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointMassStates {
    pub r: usize,
    pub v: usize,
    pub m: usize,
}

/// The mission's row templates: which items and goals, their kinds and node sets. Plain
/// data, handed over once ([`LosslessMission::template`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Template {
    pub point_mass: PointMassStates,
    /// The user constraint `norm(T) in ρ1 .. ρ2`.
    pub thrust_constraint: usize,
    pub items: Vec<ItemTemplate>,
    pub goals: Vec<GoalTemplate>,
}

/// A side of a constraint item.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Lhs,
    Rhs,
}

/// A point-mass state with a fixed initial value (the variable scaling's reference).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Boundary {
    Position,
    Velocity,
}

/// The mission-specific part of the lowering, for one set of inputs (held by the implementor):
/// the seam between this engine and the compiler's IR or an emitted crate's generated code.
/// Every value comes from the mission's own expressions; `None` says an expression could not be
/// evaluated or is not of the form its template says (the engine reports which).
pub trait LosslessMission {
    /// The row templates (the same for every fill).
    fn template(&self) -> &Template;
    /// ρ1, ρ2, m_wet, α and g at these inputs.
    fn params(&self) -> Option<Params>;
    /// The fixed initial value of `r` or `v` (`initial { r = … }`), if there is one.
    fn initial_value(&self, state: Boundary) -> Option<[f64; 3]>;
    /// One side of an affine (or thrust-homogeneous) item at node time `t`, element-wise: one
    /// function per element, written into `out` (empty on entry; the engine's storage, reused
    /// from fill to fill).
    fn lin(&self, item: usize, side: Side, t: f64, tf: f64, out: &mut Lins) -> Option<()>;
    /// One side of a conic item at node time `t`, written into `out` (empty on entry).
    fn form(&self, item: usize, side: Side, t: f64, tf: f64, out: &mut FormBuf) -> Option<()>;
    /// The constant bound of a mass item (kg).
    fn mass_bound(&self, item: usize) -> Option<f64>;
    /// `ln` of the largest positive lower bound on the final mass.
    fn final_mass_floor(&self) -> Option<f64>;
    /// A [`GoalKind::FinalMass`] goal's value with `initial(m) = m_wet`, `final(m) = m_final`
    /// and every other state and control zero.
    fn goal_at_final_mass(&self, goal: usize, m_wet: f64, m_final: f64, tf: f64) -> Option<f64>;
    /// A [`GoalKind::Conic`] goal's form (at the last node, `t = tf`), written into `out`
    /// (empty on entry).
    fn goal_form(&self, goal: usize, tf: f64, out: &mut FormBuf) -> Option<()>;
    /// The fixed final value of `r` or `v` (`final { v = … }`), if there is one (the tf
    /// bracket's necessary conditions, [`super::drive::physical_bounds`]).
    fn final_value(&self, state: Boundary) -> Option<[f64; 3]>;
    /// The constant lower bounds on the final mass (`final { m >= m_dry }`), kg.
    fn final_mass_bounds(&self) -> Vec<f64>;
    /// The physical value of goal `goal` (a lexicographic stage's objective, in the user's
    /// units) on a node trajectory over `[0, tf]`.
    fn goal_value(&self, goal: usize, nodes: &NodeData, tf: f64) -> Option<f64>;
}

/// A mission behind a reference is the mission (so that a fill or a driver may borrow it).
impl<M: LosslessMission + ?Sized> LosslessMission for &M {
    fn template(&self) -> &Template {
        (**self).template()
    }
    fn params(&self) -> Option<Params> {
        (**self).params()
    }
    fn initial_value(&self, state: Boundary) -> Option<[f64; 3]> {
        (**self).initial_value(state)
    }
    fn lin(&self, item: usize, side: Side, t: f64, tf: f64, out: &mut Lins) -> Option<()> {
        (**self).lin(item, side, t, tf, out)
    }
    fn form(&self, item: usize, side: Side, t: f64, tf: f64, out: &mut FormBuf) -> Option<()> {
        (**self).form(item, side, t, tf, out)
    }
    fn mass_bound(&self, item: usize) -> Option<f64> {
        (**self).mass_bound(item)
    }
    fn final_mass_floor(&self) -> Option<f64> {
        (**self).final_mass_floor()
    }
    fn goal_at_final_mass(&self, goal: usize, m_wet: f64, m_final: f64, tf: f64) -> Option<f64> {
        (**self).goal_at_final_mass(goal, m_wet, m_final, tf)
    }
    fn goal_form(&self, goal: usize, tf: f64, out: &mut FormBuf) -> Option<()> {
        (**self).goal_form(goal, tf, out)
    }
    fn final_value(&self, state: Boundary) -> Option<[f64; 3]> {
        (**self).final_value(state)
    }
    fn final_mass_bounds(&self) -> Vec<f64> {
        (**self).final_mass_bounds()
    }
    fn goal_value(&self, goal: usize, nodes: &NodeData, tf: f64) -> Option<f64> {
        (**self).goal_value(goal, nodes, tf)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum LowerError {
    /// A parameter could not be evaluated or is out of range (message in words).
    Parameter(String),
    /// A constraint could not be written for these inputs (e.g. its curvature changed sign).
    Constraint {
        constraint: usize,
        message: String,
    },
    Sparse(String),
    /// The cone solver could not be set up or updated with the filled program.
    Solver(String),
}

impl std::fmt::Display for LowerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LowerError::Parameter(m) => write!(f, "{m}"),
            LowerError::Constraint { message, .. } => write!(f, "{message}"),
            LowerError::Sparse(m) => write!(f, "internal sparse assembly error: {m}"),
            LowerError::Solver(m) => write!(f, "the solver could not be set up: {m}"),
        }
    }
}

/// Options of the lowering that are not in the mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    pub scheme: Scheme,
    /// Scale variables from the units and boundary values (see the module docs).
    pub scaling: bool,
    /// How the lower thrust bound `σ ≥ ρ1 e^{−z}` is written (part of the structure).
    pub lower_bound: LowerBound,
}

/// The form of the lower thrust bound `σ ≥ ρ1 e^{−z}` (a convex set: σ above a convex function).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LowerBound {
    /// A second-order cone: the quadratic `ρ1 e^{−z_c}[1 − δ + c δ²/2]`, δ = z − z_c, about the
    /// bottom `z_c` of the mass band (A&P 2007 Eq. 36 with c = 1: above the exponential on the
    /// band, a restriction; the outer approximation takes the c ≤ 1 that puts it below).
    Taylor,
    /// Exact: `(ρ1/m_wet)(ln m_wet − z), ρ1/m_wet, σ` in Clarabel's exponential cone
    /// `{(x, y, w): y e^{x/y} ≤ w}`, i.e. `ρ1 e^{−z} ≤ σ`.
    Exponential,
}

/// The fixed part of a lowered problem for one node count.
#[derive(Debug, Clone)]
pub struct Structure {
    pub nodes: usize,
    pub n: usize,
    pub m: usize,
    pub options: Options,
    pub stages: usize,
    replay: Replay,
    /// The built program (the template of a [`fill`]).
    program: ConeProgram,
}

/// Values for one fill: the whole program plus the variable scaling to undo.
#[derive(Debug, Clone)]
pub struct Filled {
    pub program: ConeProgram,
    pub scale: Vec<f64>,
    pub offset: Vec<f64>,
    pub params: Params,
    /// The emission's working storage, kept from fill to fill: a refill of the structure it
    /// was built for writes into it and allocates nothing.
    scratch: Scratch,
}

/// Rows `Σ coef · x_phys + constant` of one block, one after another.
#[derive(Debug, Clone, Default)]
struct Rows {
    terms: Vec<(usize, f64)>,
    /// Per row: the end of its terms and its constant.
    ends: Vec<(usize, f64)>,
}

impl Rows {
    fn clear(&mut self) {
        self.terms.clear();
        self.ends.clear();
    }

    fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    fn len(&self) -> usize {
        self.ends.len()
    }

    /// Appends a row with these terms, as given.
    fn push(&mut self, terms: &[(usize, f64)], constant: f64) {
        self.push_iter(terms.iter().copied(), constant);
    }

    fn push_iter(&mut self, terms: impl Iterator<Item = (usize, f64)>, constant: f64) {
        self.terms.extend(terms);
        self.ends.push((self.terms.len(), constant));
    }

    /// Appends a row with these terms sorted by column (stably: repeated columns keep their
    /// order) and repeated columns summed in that order.
    fn push_merged(&mut self, terms: impl Iterator<Item = (usize, f64)>, constant: f64) {
        let start = self.terms.len();
        self.terms.extend(terms);
        // Insertion sort: stable, in place (no allocation), and rows are short.
        let t = &mut self.terms[start..];
        for i in 1..t.len() {
            let mut j = i;
            while j > 0 && t[j - 1].0 > t[j].0 {
                t.swap(j - 1, j);
                j -= 1;
            }
        }
        let mut end = start;
        for i in start..self.terms.len() {
            let (c, v) = self.terms[i];
            if end > start && self.terms[end - 1].0 == c {
                self.terms[end - 1].1 += v;
            } else {
                self.terms[end] = (c, v);
                end += 1;
            }
        }
        self.terms.truncate(end);
        self.ends.push((end, constant));
    }

    /// Appends a term to the last row.
    fn push_term(&mut self, col: usize, c: f64) {
        if let Some(last) = self.ends.last_mut() {
            self.terms.push((col, c));
            last.0 = self.terms.len();
        }
    }

    fn row(&self, i: usize) -> (&[(usize, f64)], f64) {
        let (end, constant) = self.ends[i];
        let start = i.checked_sub(1).map_or(0, |j| self.ends[j].0);
        (&self.terms[start..end], constant)
    }

    fn iter(&self) -> impl Iterator<Item = (&[(usize, f64)], f64)> {
        (0..self.len()).map(|i| self.row(i))
    }
}

/// What one emission writes: the rows through the program builder, laid out by cone class (one
/// zero cone, one nonnegative cone, the second-order cones, the exponential cones), and the
/// variables' scaling.
#[derive(Debug, Clone)]
struct Emission {
    p: ProgramBuilder,
    scale: Vec<f64>,
    offset: Vec<f64>,
}

impl Default for Emission {
    fn default() -> Emission {
        Emission {
            p: ProgramBuilder::new(RowOrder::ByClass, BlockScale::EachPass),
            scale: Vec::new(),
            offset: Vec::new(),
        }
    }
}

/// The storage an emission works in besides what it writes: one block's rows, an epigraph's,
/// an item's sides and their difference, the mass band.
#[derive(Debug, Clone, Default)]
struct Work {
    rows: Rows,
    epigraph: Rows,
    lhs: Lins,
    rhs: Lins,
    difference: Lins,
    form_lhs: FormBuf,
    form_rhs: FormBuf,
    form: FormBuf,
    band: MassBand,
}

/// Everything an emission allocates, kept by [`Filled`] so that a refill reuses it.
#[derive(Debug, Clone, Default)]
struct Scratch {
    emission: Emission,
    work: Work,
}

struct Emitter<'a, M: LosslessMission + ?Sized> {
    mission: &'a M,
    template: &'a Template,
    nodes: usize,
    e: &'a mut Emission,
}

/// Element `i` of a side, a scalar side broadcast over the other's elements (zero past its
/// end).
fn broadcast(x: &Lins, i: usize) -> LinRef<'_> {
    x.get(if x.len() == 1 { 0 } else { i }).unwrap_or(LinRef {
        terms: &[],
        constant: 0.0,
    })
}

impl<M: LosslessMission + ?Sized> Emitter<'_, M> {
    fn col(&self, v: VarRef, k: usize) -> usize {
        let node = match v.node {
            NodeSel::Current => k,
            NodeSel::First => 0,
            NodeSel::Last => self.nodes - 1,
        };
        node * PER_NODE + slot_offset(v.slot)
    }

    /// Appends the row of `factor · (Σ cᵢ xᵢ + constant)` at node `k` (`Lin::scale`, then
    /// repeated columns merged).
    fn lin_row(
        &self,
        rows: &mut Rows,
        terms: &[(VarRef, f64)],
        constant: f64,
        factor: f64,
        k: usize,
    ) {
        // `x · 1` is `x` exactly: an unscaled row is the same to the bit.
        rows.push_merged(
            terms.iter().map(|&(v, c)| (self.col(v, k), c * factor)),
            constant * factor,
        );
    }

    fn aux(&mut self, scale: f64) -> usize {
        self.e.scale.push(scale);
        self.e.offset.push(0.0);
        self.e.p.var()
    }

    /// Appends one cone block. `active = false` (or an identically zero block) writes a
    /// trivially satisfied block with the same pattern: zero coefficients, `s` strictly inside.
    fn block(&mut self, kind: ConeClass, rows: &Rows, origin: RowOrigin, active: bool) {
        if rows.is_empty() {
            return;
        }
        let Emission { p, scale, offset } = &mut *self.e;
        // The block's largest coefficient (its scaling) and whether it is identically zero;
        // then the rows, computed again the same way, scaled.
        let mut biggest = 0.0f64;
        let mut b_zero = true;
        for (terms, constant) in rows.iter() {
            let mut b = constant;
            for &(c, k) in terms {
                let a = -k * scale[c];
                b += k * offset[c];
                biggest = biggest.max(a.abs());
            }
            b_zero &= b == 0.0;
        }
        let zero = biggest == 0.0 && b_zero;
        let f = p.block(kind, biggest);
        let off = !active || zero;
        for (i, (terms, constant)) in rows.iter().enumerate() {
            let b = if off {
                kind.interior(i)
            } else {
                let mut b = constant;
                for &(c, k) in terms {
                    b += k * offset[c];
                }
                b * f
            };
            p.row(origin, b);
            for &(c, k) in terms {
                p.entry(c, if off { 0.0 } else { -k * scale[c] * f });
            }
        }
    }

    fn constraint_err(&self, item: &ItemTemplate, what: &str) -> LowerError {
        LowerError::Constraint {
            constraint: item.constraint,
            message: format!(
                "constraint {} cannot be lowered: {what}",
                item.constraint + 1
            ),
        }
    }

    fn item(
        &mut self,
        w: &mut Work,
        index: usize,
        item: &ItemTemplate,
        r: &Request,
    ) -> Result<(), LowerError> {
        let last = self.nodes - 1;
        let tag = RowTag::Constraint(item.constraint);
        // The nodes it holds at: (node, its row origin's node, active).
        let (once, window) = match item.at {
            At::Initial => (Some((0, 0)), None),
            At::Final => (Some((last, last as u32)), None),
            At::Path(_) if item.once => (Some((last, RowOrigin::NO_NODE)), None),
            At::Path(w) => (None, Some(w)),
        };
        let count = if once.is_some() { 1 } else { self.nodes };
        // Forms in relative node selectors do not depend on the node unless `t`/`tau` appear:
        // asked for once per fill.
        let mut asked = false;
        for i in 0..count {
            let (k, node, active) = match once {
                Some((k, node)) => (k, node, true),
                None => (
                    i,
                    i as u32,
                    window.is_none_or(|w| in_window(w, i, self.nodes, r.tf)),
                ),
            };
            let origin = RowOrigin { tag, node };
            let t = node_time(k, self.nodes, r.tf);
            match item.kind {
                ItemKind::Affine | ItemKind::ThrustHomogeneous => {
                    let kind = if item.rel == Relation::Eq {
                        ConeClass::Zero
                    } else {
                        ConeClass::Nonneg
                    };
                    if !asked || item.time_dependent {
                        w.lhs.clear();
                        self.mission
                            .lin(index, Side::Lhs, t, r.tf, &mut w.lhs)
                            .ok_or_else(|| self.constraint_err(item, "not affine"))?;
                        w.rhs.clear();
                        self.mission
                            .lin(index, Side::Rhs, t, r.tf, &mut w.rhs)
                            .ok_or_else(|| self.constraint_err(item, "not affine"))?;
                        let (hi, lo) = match item.rel {
                            Relation::Eq | Relation::Ge => (&w.lhs, &w.rhs),
                            Relation::Le => (&w.rhs, &w.lhs),
                        };
                        w.difference.clear();
                        for i in 0..hi.len().max(lo.len()) {
                            w.difference
                                .push_difference(broadcast(hi, i), broadcast(lo, i));
                        }
                        asked = true;
                    }
                    w.rows.clear();
                    for l in w.difference.iter() {
                        self.lin_row(&mut w.rows, l.terms, l.constant, 1.0, k);
                    }
                    self.block(kind, &w.rows, origin, active);
                }
                ItemKind::Conic => {
                    if !asked || item.time_dependent {
                        w.form_lhs.clear();
                        self.mission
                            .form(index, Side::Lhs, t, r.tf, &mut w.form_lhs)
                            .ok_or_else(|| self.constraint_err(item, "not a cone"))?;
                        w.form_rhs.clear();
                        self.mission
                            .form(index, Side::Rhs, t, r.tf, &mut w.form_rhs)
                            .ok_or_else(|| self.constraint_err(item, "not a cone"))?;
                        // d ≤ 0 with d convex.
                        match item.rel {
                            Relation::Le => w.form.set_plus(&w.form_lhs, &w.form_rhs, -1.0),
                            Relation::Ge => w.form.set_plus(&w.form_rhs, &w.form_lhs, -1.0),
                            Relation::Eq => {
                                return Err(self
                                    .constraint_err(item, "an equality with norms is not convex"))
                            }
                        }
                        if !w.form.is_convex() {
                            return Err(self.constraint_err(
                                item,
                                "its curvature changed with these inputs (a negative weight on a norm)",
                            ));
                        }
                        asked = true;
                    }
                    self.conic_le0(w, k, origin, active);
                }
                ItemKind::MassBound => {
                    let node_k = match item.mass_node {
                        MassNode::Final => last,
                        MassNode::Initial => 0,
                        MassNode::Current => k,
                    };
                    let c = self.mission.mass_bound(index).ok_or_else(|| {
                        self.constraint_err(item, "the mass bound is not a constant")
                    })?;
                    let z = node_k * PER_NODE + 6;
                    let lnc = c.max(1e-300).ln();
                    let relaxed = r.relax_final_mass && item.rel == Relation::Ge && node_k == last;
                    let trivially_true = (c <= 0.0 && item.rel == Relation::Ge) || relaxed;
                    w.rows.clear();
                    match item.rel {
                        Relation::Eq | Relation::Ge => w.rows.push(&[(z, 1.0)], -lnc),
                        Relation::Le => w.rows.push(&[(z, -1.0)], lnc),
                    }
                    let kind = if item.rel == Relation::Eq {
                        ConeClass::Zero
                    } else {
                        ConeClass::Nonneg
                    };
                    let origin = RowOrigin {
                        tag,
                        node: node_k as u32,
                    };
                    self.block(kind, &w.rows, origin, active && !trivially_true);
                }
            }
        }
        Ok(())
    }

    /// `d.affine + Σ cᵢ‖Aᵢ‖ ≤ 0` with `cᵢ ≥ 0` (`d` = `w.form`): one SOC for a single norm,
    /// else epigraphs.
    fn conic_le0(&mut self, w: &mut Work, k: usize, origin: RowOrigin, active: bool) {
        let d = &w.form;
        w.rows.clear();
        self.lin_row(&mut w.rows, &d.terms, d.constant, -1.0, k);
        match d.norm_count() {
            0 => self.block(ConeClass::Nonneg, &w.rows, origin, active),
            1 => {
                let c = d.weight(0);
                for l in d.norm_args(0) {
                    self.lin_row(&mut w.rows, l.terms, l.constant, c, k);
                }
                self.block(ConeClass::SecondOrder, &w.rows, origin, active);
            }
            n => {
                for i in 0..n {
                    let t = self.norm_epigraph(&mut w.epigraph, d, i, k, origin, active);
                    w.rows.push_term(t, -d.weight(i));
                }
                self.block(ConeClass::Nonneg, &w.rows, origin, active);
            }
        }
    }

    /// A new epigraph variable `t ≥ ‖A‖` of `form`'s norm `i` (one SOC block), scaled like the
    /// first variable of `A`; returns its column.
    fn norm_epigraph(
        &mut self,
        rows: &mut Rows,
        form: &FormBuf,
        i: usize,
        k: usize,
        origin: RowOrigin,
        active: bool,
    ) -> usize {
        let s = form
            .norm_args(i)
            .flat_map(|l| l.terms.first())
            .map(|(v, _)| self.e.scale[self.col(*v, k)])
            .next()
            .unwrap_or(1.0);
        let t = self.aux(s);
        rows.clear();
        rows.push(&[(t, 1.0)], 0.0);
        for l in form.norm_args(i) {
            self.lin_row(rows, l.terms, l.constant, 1.0, k);
        }
        self.block(ConeClass::SecondOrder, rows, origin, active);
        t
    }

    /// The lossless thrust and mass rows at node `k` (A&P 2007 Eqs. 34, 36, as approximated by
    /// `nb`) and the relaxation `‖u‖ ≤ σ`.
    fn thrust_rows(&mut self, rows: &mut Rows, k: usize, p: &Params, nb: &NodeBounds) {
        let relax = RowTag::Relaxation;
        let bounds = RowTag::Constraint(self.template.thrust_constraint);
        let mass = RowTag::MassBand;
        let base = k * PER_NODE;
        let (z, sigma) = (base + 6, base + 10);
        let node = k as u32;
        rows.clear();
        rows.push(&[(sigma, 1.0)], 0.0);
        for i in 0..3 {
            rows.push(&[(base + 7 + i, 1.0)], 0.0);
        }
        self.block(
            ConeClass::SecondOrder,
            rows,
            RowOrigin { tag: relax, node },
            true,
        );
        let origin = RowOrigin { tag: bounds, node };
        rows.clear();
        match nb.lower {
            LowerRows::Taylor { centre, weight } => {
                // σ ≥ μ1(1 − δ + c δ²/2), δ = z − z_c: with y = σ − μ1(1 − δ), w = y/S and
                // κ = c μ1/S, (√κ δ)² ≤ 2w ⇔ ‖(2√κ δ, 2w − 1)‖ ≤ 2w + 1.
                let mu1 = p.rho1 * (-centre).exp();
                let s = (p.rho2 / p.m_wet).max(1e-12);
                let kappa = (weight * mu1 / s).max(0.0);
                // 2w + b with 2w = 2(σ + μ1 z − μ1(1 + z_c))/S
                let w_terms = [(sigma, 2.0 / s), (z, 2.0 * mu1 / s)];
                let w = |b: f64| -2.0 * mu1 * (1.0 + centre) / s + b;
                rows.push(&w_terms, w(1.0));
                rows.push(&[(z, 2.0 * kappa.sqrt())], -2.0 * kappa.sqrt() * centre);
                rows.push(&w_terms, w(-1.0));
                self.block(ConeClass::SecondOrder, rows, origin, true);
            }
            LowerRows::Exponential => {
                // (y0 (ln m_wet − z), y0, σ) ∈ K_exp with y0 = ρ1/m_wet: y0 e^{ln m_wet − z} ≤ σ.
                let y0 = p.rho1 / p.m_wet;
                rows.push(&[(z, -y0)], y0 * p.m_wet.ln());
                rows.push(&[], y0);
                rows.push(&[(sigma, 1.0)], 0.0);
                self.block(ConeClass::Exponential, rows, origin, true);
            }
        }
        // Upper bound, linear: σ ≤ v + slope (z − z_c) (a tangent or a secant of ρ2 e^{−z}).
        let (upper, on) = match nb.upper {
            Some(l) => (l, true),
            None => (
                UpperLine {
                    centre: 0.0,
                    value: 1.0,
                    slope: 0.0,
                },
                false,
            ),
        };
        rows.clear();
        rows.push(
            &[(sigma, -1.0), (z, upper.slope)],
            upper.value - upper.slope * upper.centre,
        );
        self.block(ConeClass::Nonneg, rows, origin, on);
        if k > 0 {
            let origin = RowOrigin { tag: mass, node };
            rows.clear();
            rows.push(&[(z, 1.0)], -nb.band_lo.unwrap_or(0.0));
            self.block(ConeClass::Nonneg, rows, origin, nb.band_lo.is_some());
            rows.clear();
            rows.push(&[(z, -1.0)], nb.band_hi);
            self.block(ConeClass::Nonneg, rows, origin, true);
        }
    }

    fn dynamics(&mut self, rows: &mut Rows, k: usize, st: &Step, p: &Params) {
        let pm = self.template.point_mass;
        let (a, b) = (k * PER_NODE, (k + 1) * PER_NODE);
        let node = k as u32;
        rows.clear();
        for i in 0..3 {
            rows.push(
                &[
                    (b + i, 1.0),
                    (a + i, -1.0),
                    (a + 3 + i, -st.pv),
                    (b + 3 + i, -st.pv1),
                    (a + 7 + i, -st.pu),
                    (b + 7 + i, -st.pu1),
                ],
                -st.pg * p.g[i],
            );
        }
        let tag = RowTag::Dynamics(Some(pm.r));
        self.block(ConeClass::Zero, rows, RowOrigin { tag, node }, true);
        rows.clear();
        for i in 0..3 {
            rows.push(
                &[
                    (b + 3 + i, 1.0),
                    (a + 3 + i, -1.0),
                    (a + 7 + i, -st.qu),
                    (b + 7 + i, -st.qu1),
                ],
                -st.qg * p.g[i],
            );
        }
        let tag = RowTag::Dynamics(Some(pm.v));
        self.block(ConeClass::Zero, rows, RowOrigin { tag, node }, true);
        rows.clear();
        rows.push(
            &[
                (b + 6, 1.0),
                (a + 6, -1.0),
                (a + 10, p.alpha * st.ws),
                (b + 10, p.alpha * st.ws1),
            ],
            0.0,
        );
        let tag = RowTag::Dynamics(Some(pm.m));
        self.block(ConeClass::Zero, rows, RowOrigin { tag, node }, true);
    }

    /// Objective (stage `r.stage`) and stage-bound rows of every stage.
    fn goals(&mut self, w: &mut Work, r: &Request, p: &Params) -> Result<(), LowerError> {
        let last = self.nodes - 1;
        let z_n = last * PER_NODE + 6;
        for (j, goal) in self.template.goals.iter().enumerate() {
            let otag = RowTag::Objective(j);
            let btag = RowTag::StageBound(j);
            let current = j == r.stage;
            let sense = goal.sense;
            let bound = r.bounds.get(j).copied().filter(|_| j < r.stage);
            let kept_origin = RowOrigin {
                tag: btag,
                node: RowOrigin::NO_NODE,
            };
            match goal.kind {
                GoalKind::FinalMass => {
                    let (c0, cf) = self.mass_affine(j, r, p)?;
                    let s = if sense == Sense::Minimize { 1.0 } else { -1.0 };
                    if current {
                        // minimize s·cf·m_N ⇔ minimize sign(s·cf)·z_N (e^z is increasing).
                        self.e.p.q_mut()[z_n] += (s * cf).signum();
                    }
                    // Kept: s(c0 + cf m) ≤ s B.
                    w.rows.clear();
                    let active = match bound {
                        Some(bnd) => {
                            let ratio = (bnd - c0) / cf;
                            if s * cf < 0.0 {
                                w.rows.push(&[(z_n, 1.0)], -ratio.max(1e-300).ln());
                                ratio > 0.0
                            } else {
                                w.rows.push(&[(z_n, -1.0)], ratio.max(1e-300).ln());
                                true
                            }
                        }
                        None => {
                            w.rows.push(&[(z_n, 1.0)], 0.0);
                            false
                        }
                    };
                    self.block(ConeClass::Nonneg, &w.rows, kept_origin, active);
                }
                GoalKind::Conic => {
                    w.form.clear();
                    self.mission
                        .goal_form(j, r.tf, &mut w.form)
                        .ok_or_else(|| {
                            LowerError::Parameter(format!(
                                "objective {} is not a cone expression",
                                j + 1
                            ))
                        })?;
                    if sense == Sense::Maximize {
                        w.form.scale(-1.0);
                    }
                    if !w.form.is_convex() {
                        return Err(LowerError::Parameter(format!(
                            "objective {} changed curvature with these inputs",
                            j + 1
                        )));
                    }
                    // Epigraph variables tᵢ ≥ ‖Aᵢ‖; objective = affine + Σ cᵢ tᵢ.
                    let f = &w.form;
                    w.rows.clear();
                    self.lin_row(&mut w.rows, &f.terms, f.constant, 1.0, last);
                    let origin = RowOrigin {
                        tag: otag,
                        node: RowOrigin::NO_NODE,
                    };
                    for i in 0..f.norm_count() {
                        let t = self.norm_epigraph(&mut w.epigraph, f, i, last, origin, true);
                        w.rows.push_term(t, f.weight(i));
                    }
                    let (total, constant) = w.rows.row(0);
                    if current {
                        for &(col, c) in total {
                            self.e.p.q_mut()[col] += c * self.e.scale[col];
                        }
                    }
                    // Kept: objective ≤ B (in the minimized sign).
                    let sgn = if sense == Sense::Minimize { 1.0 } else { -1.0 };
                    w.epigraph.clear();
                    w.epigraph.push_iter(
                        total.iter().map(|&(c, k)| (c, -k)),
                        bound.map_or(0.0, |b| sgn * b) - constant,
                    );
                    self.block(ConeClass::Nonneg, &w.epigraph, kept_origin, bound.is_some());
                }
            }
        }
        Ok(())
    }

    /// `value = c0 + cf · final(m)` with `initial(m) = m_wet`.
    fn mass_affine(&self, goal: usize, r: &Request, p: &Params) -> Result<(f64, f64), LowerError> {
        let at = |mf: f64| -> Result<f64, LowerError> {
            self.mission
                .goal_at_final_mass(goal, p.m_wet, mf, r.tf)
                .ok_or_else(|| {
                    LowerError::Parameter("the mass objective cannot be evaluated".into())
                })
        };
        let c0 = at(0.0)?;
        let cf = at(1.0)? - c0;
        if cf == 0.0 {
            return Err(LowerError::Parameter(
                "the objective does not depend on the final mass".into(),
            ));
        }
        Ok((c0, cf))
    }
}

/// The lower thrust bound's rows at one node.
#[derive(Debug, Clone, Copy, PartialEq)]
enum LowerRows {
    /// `σ ≥ ρ1 e^{−z_c}(1 − δ + c δ²/2)`, δ = z − z_c.
    Taylor {
        centre: f64,
        weight: f64,
    },
    Exponential,
}

/// `σ ≤ value + slope · (z − centre)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct UpperLine {
    centre: f64,
    value: f64,
    slope: f64,
}

/// What the thrust and mass-band rows of one node say.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NodeBounds {
    lower: LowerRows,
    /// `None`: no upper bound (row written inactive).
    upper: Option<UpperLine>,
    /// `z ≥ band_lo` (`None`: row inactive) and `z ≤ band_hi`.
    band_lo: Option<f64>,
    band_hi: f64,
}

/// The tangent of `ρ2 e^{−z}` at `c`: below the convex function everywhere.
fn tangent(rho2: f64, c: f64) -> UpperLine {
    let v = rho2 * (-c).exp();
    UpperLine {
        centre: c,
        value: v,
        slope: -v,
    }
}

/// The secant of `ρ2 e^{−z}` over `[a, b]`: above the convex function on the interval.
fn secant(rho2: f64, a: f64, b: f64) -> UpperLine {
    let v = rho2 * (-a).exp();
    let w = (b - a).max(0.0);
    let slope = if w > 0.0 { v * (-w).exp_m1() / w } else { -v };
    UpperLine {
        centre: a,
        value: v,
        slope,
    }
}

/// The rows of node `k` for the fill's [`Approximation`] (see there and [`MassBand`]).
fn node_bounds(
    p: &Params,
    band: &MassBand,
    floor: Option<f64>,
    k: usize,
    t: f64,
    r: &Request,
    form: LowerBound,
) -> NodeBounds {
    let hi = band.hi[k];
    let lower = |centre: f64, weight: f64| match form {
        LowerBound::Taylor => LowerRows::Taylor { centre, weight },
        LowerBound::Exponential => LowerRows::Exponential,
    };
    // The final mass bound keeps every z_k ≥ ln m_dry (z never increases), unless the search
    // has left that bound out.
    let kept_floor = floor.filter(|_| !r.relax_final_mass);
    match r.approximation {
        Approximation::Inner { centre } => {
            // Without a band (the mass could be used up) the inner problem keeps A&P's
            // continuous bound, kept above a tiny mass so that ln is defined.
            let base = band.lo[k]
                .unwrap_or_else(|| (p.m_wet - p.alpha * p.rho2 * t).max(1e-6 * p.m_wet).ln())
                .min(hi);
            // The quadratic and the default tangent about the lowest mass the solution can
            // have; under a relaxed final mass bound any solution kept meets it at every node.
            let bottom = floor.map_or(base, |f| base.max(f)).min(hi);
            let row_lo = kept_floor.map_or(base, |f| base.max(f)).min(hi);
            let c = centre
                .and_then(|c| c.get(k).copied())
                .filter(|c| c.is_finite())
                .unwrap_or(bottom);
            NodeBounds {
                lower: lower(bottom, 1.0),
                upper: Some(tangent(p.rho2, c)),
                band_lo: Some(row_lo),
                band_hi: hi,
            }
        }
        Approximation::Outer => {
            let lo = match (band.lo[k], kept_floor) {
                (Some(b), Some(f)) => Some(b.max(f)),
                (None, Some(f)) => Some(f),
                (b, None) => b,
            }
            .map(|l| l.min(hi));
            match lo {
                Some(lo) => NodeBounds {
                    lower: lower(lo, outer_quadratic_weight(hi - lo)),
                    upper: Some(secant(p.rho2, lo, hi)),
                    band_lo: Some(lo),
                    band_hi: hi,
                },
                // No lower mass bound: the tangent of ρ1 e^{−z} at the top of the band is
                // below it everywhere, and nothing bounds σ from above.
                None => NodeBounds {
                    lower: lower(hi, 0.0),
                    upper: None,
                    band_lo: None,
                    band_hi: hi,
                },
            }
        }
    }
}

/// Scale of `z − ln m_wet`. Measured on the seven A&P cases (total Clarabel iterations of the
/// tf searches): 1 → 941, 3 → 933, 10 → 876, 30 → 943; see docs/performance.md.
const Z_SCALE: f64 = 10.0;

/// The variable scaling for these inputs (see the module docs), written into `scale` and
/// `offset`.
fn scaling<M: LosslessMission + ?Sized>(
    mission: &M,
    nodes: usize,
    p: &Params,
    on: bool,
    scale: &mut Vec<f64>,
    offset: &mut Vec<f64>,
) {
    scale.clear();
    offset.clear();
    let n = nodes * PER_NODE;
    if !on {
        scale.resize(n, 1.0);
        offset.resize(n, 0.0);
        return;
    }
    // ‖r0‖ and ‖v0‖ from the initial conditions `r = …`, `v = …`.
    let boundary = |state: Boundary| -> f64 {
        mission
            .initial_value(state)
            .map(|x| x.iter().map(|x| x * x).sum::<f64>().sqrt())
            .filter(|x| *x > 0.0 && x.is_finite())
            .unwrap_or(1.0)
    };
    let sr = boundary(Boundary::Position);
    let sv = boundary(Boundary::Velocity);
    let su = (p.rho2 / p.m_wet).max(1e-12);
    let zref = p.m_wet.ln();
    for _ in 0..nodes {
        scale.extend([sr, sr, sr, sv, sv, sv, Z_SCALE, su, su, su, su]);
        offset.extend([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, zref, 0.0, 0.0, 0.0, 0.0]);
    }
}

/// Runs the emission for `nodes` nodes into `scratch` (its storage reused).
fn emit<M: LosslessMission + ?Sized>(
    mission: &M,
    nodes: usize,
    options: Options,
    r: &Request,
    scratch: &mut Scratch,
) -> Result<Params, LowerError> {
    let template = mission.template();
    let p = mission.params().ok_or_else(|| LowerError::Parameter("the model parameters (gravity, alpha, thrust bounds, wet mass) must be constants or inputs".into()))?;
    if !(p.alpha > 0.0 && p.rho1 >= 0.0 && p.rho2 > p.rho1 && p.m_wet > 0.0) {
        return Err(LowerError::Parameter(format!(
            "lossless needs alpha > 0, 0 <= rho1 < rho2 and a positive wet mass (alpha = {}, rho1 = {} N, rho2 = {} N, m_wet = {} kg)",
            p.alpha, p.rho1, p.rho2, p.m_wet
        )));
    }
    let Scratch {
        emission: e,
        work: w,
        ..
    } = scratch;
    scaling(
        mission,
        nodes,
        &p,
        options.scaling,
        &mut e.scale,
        &mut e.offset,
    );
    e.p.start(nodes * PER_NODE);
    let mut em = Emitter {
        mission,
        template,
        nodes,
        e,
    };
    let dt = if nodes > 1 {
        r.tf / (nodes - 1) as f64
    } else {
        r.tf
    };
    let step = Step::new(options.scheme, dt);
    for k in 0..nodes - 1 {
        em.dynamics(&mut w.rows, k, &step, &p);
    }
    if options.scheme == Scheme::Zoh {
        // Under ZOH the last node's control acts on no interval: hold it (u_N = u_{N−1},
        // σ_N = σ_{N−1}) so that it is the control actually flown at touchdown.
        let (a, b) = ((nodes - 2) * PER_NODE, (nodes - 1) * PER_NODE);
        w.rows.clear();
        for i in 7..11 {
            w.rows.push(&[(b + i, 1.0), (a + i, -1.0)], 0.0);
        }
        let tag = RowTag::Relaxation;
        em.block(
            ConeClass::Zero,
            &w.rows,
            RowOrigin {
                tag,
                node: (nodes - 1) as u32,
            },
            true,
        );
    }
    for (i, it) in template.items.iter().enumerate() {
        em.item(w, i, it, r)?;
    }
    w.band.fill(&p, step.ws, step.ws1, nodes);
    let floor = mission.final_mass_floor();
    for k in 0..nodes {
        let nb = node_bounds(
            &p,
            &w.band,
            floor,
            k,
            node_time(k, nodes, r.tf),
            r,
            options.lower_bound,
        );
        em.thrust_rows(&mut w.rows, k, &p, &nb);
    }
    em.goals(w, r, &p)?;
    // Normalize the objective.
    let q = em.e.p.q_mut();
    let big = q.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if big > 0.0 {
        for x in q.iter_mut() {
            *x /= big;
        }
    }
    Ok(p)
}

impl Structure {
    /// The structure for `nodes` nodes; `r` gives representative values (any tf > 0).
    pub fn build<M: LosslessMission + ?Sized>(
        mission: &M,
        nodes: usize,
        options: Options,
        r: &Request,
    ) -> Result<Structure, LowerError> {
        Ok(Structure::build_filled(mission, nodes, options, r)?.0)
    }

    /// The structure and its first fill from one emission (what a new node count costs).
    pub fn build_filled<M: LosslessMission + ?Sized>(
        mission: &M,
        nodes: usize,
        options: Options,
        r: &Request,
    ) -> Result<(Structure, Filled), LowerError> {
        let nodes = nodes.max(2);
        let mut scratch = Scratch::default();
        let params = emit(mission, nodes, options, r, &mut scratch)?;
        let e = &mut scratch.emission;
        let (program, replay) =
            e.p.build()
                .map_err(|err| LowerError::Sparse(err.to_string()))?;
        let (m, n) = replay.size();
        let structure = Structure {
            nodes,
            n,
            m,
            options,
            stages: mission.template().goals.len(),
            replay,
            program: program.clone(),
        };
        let filled = Filled {
            program,
            scale: e.scale.clone(),
            offset: e.offset.clone(),
            params,
            scratch,
        };
        Ok((structure, filled))
    }
}

/// Refills `out` (a program of structure `s`) in place for new arguments: values only, and
/// with no allocation (the emission works in storage `out` keeps). On an error `out` is left
/// as it was.
pub fn fill_into<M: LosslessMission + ?Sized>(
    s: &Structure,
    mission: &M,
    r: &Request,
    out: &mut Filled,
) -> Result<(), LowerError> {
    let params = emit(mission, s.nodes, s.options, r, &mut out.scratch)?;
    let e = &mut out.scratch.emission;
    e.p.refill(&s.replay, &mut out.program)
        .map_err(|_| LowerError::Sparse("the fill does not match the structure".into()))?;
    out.scale.clone_from(&e.scale);
    out.offset.clone_from(&e.offset);
    out.params = params;
    Ok(())
}

/// The values of the program for one fill (see [`Request`]), in a program of its own.
pub fn fill<M: LosslessMission + ?Sized>(
    s: &Structure,
    mission: &M,
    r: &Request,
) -> Result<Filled, LowerError> {
    let mut out = Filled {
        program: s.program.clone(),
        scale: Vec::new(),
        offset: Vec::new(),
        params: Params {
            g: [0.0; 3],
            alpha: 0.0,
            rho1: 0.0,
            rho2: 0.0,
            m_wet: 0.0,
        },
        scratch: Scratch::default(),
    };
    fill_into(s, mission, r, &mut out)?;
    Ok(out)
}

impl Filled {
    /// Physical value of every variable from a solver iterate.
    pub fn unscale(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.scale.iter().zip(&self.offset))
            .map(|(x, (s, o))| o + s * x)
            .collect()
    }
}
