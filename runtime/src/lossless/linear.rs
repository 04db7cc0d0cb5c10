//! Affine and second-order-cone forms in the lossless variables, as data.
//!
//! A [`Lin`] is one scalar affine function `Σ cᵢ xᵢ + c₀` of decision variables, where each
//! variable is a [`VarRef`]: a lossless slot (`r`, `v`, `z = ln m`, `u = T/m`, `σ`) at a node
//! selected relative to the node being lowered ([`NodeSel`]). A [`Form`] is a scalar
//! `affine + Σ cᵢ‖Aᵢ‖` with `cᵢ ≥ 0` (convex) or `−…` (concave): what a second-order cone can
//! hold. Coefficients are numbers: a mission hands over its forms at every fill, from its
//! current inputs, `t` and `tf`, so that only values change between solves (the compiler reads
//! them from its IR, an emitted crate from generated code).

/// Which node a variable reference points at, relative to the node being lowered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NodeSel {
    Current,
    First,
    Last,
}

/// A lossless decision variable at one node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Slot {
    R(u8),
    V(u8),
    Z,
    U(u8),
    Sigma,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarRef {
    pub slot: Slot,
    pub node: NodeSel,
}

/// A scalar affine function of the lossless variables.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Lin {
    pub terms: Vec<(VarRef, f64)>,
    pub constant: f64,
}

impl Lin {
    pub fn constant(c: f64) -> Lin {
        Lin {
            terms: Vec::new(),
            constant: c,
        }
    }

    pub fn var(v: VarRef) -> Lin {
        Lin {
            terms: vec![(v, 1.0)],
            constant: 0.0,
        }
    }

    pub fn is_constant(&self) -> bool {
        self.terms.is_empty()
    }

    pub fn scale(mut self, k: f64) -> Lin {
        for t in &mut self.terms {
            t.1 *= k;
        }
        self.constant *= k;
        self
    }

    pub fn add(mut self, other: &Lin, k: f64) -> Lin {
        for &(v, c) in &other.terms {
            self.terms.push((v, c * k));
        }
        self.constant += k * other.constant;
        self
    }

    /// Merges repeated variables (keeping structurally cancelled terms as explicit zeros, so
    /// that the sparsity pattern does not depend on values).
    pub fn merged(mut self) -> Lin {
        self.terms.sort_by_key(|a| a.0);
        let mut out: Vec<(VarRef, f64)> = Vec::with_capacity(self.terms.len());
        for (v, c) in self.terms {
            match out.last_mut() {
                Some(last) if last.0 == v => last.1 += c,
                _ => out.push((v, c)),
            }
        }
        self.terms = out;
        self
    }

    pub fn uses(&self, pred: impl Fn(&VarRef) -> bool) -> bool {
        self.terms.iter().any(|(v, _)| pred(v))
    }
}

/// `affine + Σ cᵢ‖Aᵢ‖`: convex where every `cᵢ ≥ 0`, concave where every `cᵢ ≤ 0`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Form {
    pub affine: Lin,
    pub norms: Vec<(f64, Vec<Lin>)>,
}

impl Form {
    pub fn affine(l: Lin) -> Form {
        Form {
            affine: l,
            norms: Vec::new(),
        }
    }

    pub fn scale(mut self, k: f64) -> Form {
        self.affine = self.affine.scale(k);
        for n in &mut self.norms {
            n.0 *= k;
        }
        self
    }

    pub fn plus(mut self, other: Form, k: f64) -> Form {
        self.affine = self.affine.add(&other.affine, k);
        for (c, a) in other.norms {
            self.norms.push((c * k, a));
        }
        self
    }

    /// Every norm enters with a nonnegative weight (the form is convex, by its structure).
    /// Weights of exactly zero count as both signs so that a coefficient that happens to be zero
    /// does not change the verdict.
    pub fn is_convex(&self) -> bool {
        self.norms.iter().all(|(c, _)| *c >= 0.0)
    }
}

/// Where affine functions are written term by term (what [`super::rows::LosslessMission::lin`]
/// and a form's parts are written into): `term` for each `(variable, coefficient)` in order,
/// then `end` with the function's constant.
pub trait LinSink {
    fn term(&mut self, v: VarRef, c: f64);
    /// Ends the function being written.
    fn end(&mut self, constant: f64);

    /// Writes `l` (its terms in order, then its constant).
    fn lin(&mut self, l: &Lin) {
        for &(v, c) in &l.terms {
            self.term(v, c);
        }
        self.end(l.constant);
    }
}

/// Affine functions in caller-owned storage, one after another: the seam's `lin` writes an
/// item side's entries here, so that a fill reuses the storage of the last one (no allocation
/// once it has grown to the mission's size).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Lins {
    terms: Vec<(VarRef, f64)>,
    /// Per function: the end of its terms and its constant.
    ends: Vec<(usize, f64)>,
}

/// One function of a [`Lins`]: its terms and constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinRef<'a> {
    pub terms: &'a [(VarRef, f64)],
    pub constant: f64,
}

impl LinSink for Lins {
    fn term(&mut self, v: VarRef, c: f64) {
        self.terms.push((v, c));
    }

    fn end(&mut self, constant: f64) {
        self.ends.push((self.terms.len(), constant));
    }
}

impl Lins {
    pub fn clear(&mut self) {
        self.terms.clear();
        self.ends.clear();
    }

    /// Number of functions written.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    pub fn get(&self, i: usize) -> Option<LinRef<'_>> {
        let &(end, constant) = self.ends.get(i)?;
        let start = i.checked_sub(1).map_or(0, |j| self.ends[j].0);
        Some(LinRef {
            terms: &self.terms[start..end],
            constant,
        })
    }

    pub fn iter(&self) -> impl Iterator<Item = LinRef<'_>> {
        (0..self.len()).filter_map(|i| self.get(i))
    }

    /// Functions `range` (as [`Lins::iter`] numbers them).
    pub fn range(&self, range: std::ops::Range<usize>) -> impl Iterator<Item = LinRef<'_>> {
        range.filter_map(|i| self.get(i))
    }

    /// Appends `a − b` (`Lin::add(a, b, −1)`: `a`'s terms, then `b`'s negated).
    pub fn push_difference(&mut self, a: LinRef<'_>, b: LinRef<'_>) {
        for &(v, c) in a.terms {
            self.term(v, c);
        }
        // `x · (−1)` is `−x`, and `a + (−b)` is `a − b`, exactly.
        for &(v, c) in b.terms {
            self.term(v, -c);
        }
        self.end(a.constant - b.constant);
    }
}

/// Where a [`FormBuf`] stood: what [`FormBuf::scale_since`] scales from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FormMark {
    terms: usize,
    norms: usize,
}

/// A [`Form`] in caller-owned storage: the affine part's terms and constant, and the norms with
/// their weights and arguments. Written by the seam's `form`/`goal_form` (directly, or from an
/// owned [`Form`] by [`FormBuf::set`]), combined by the engine; reused from fill to fill.
///
/// A form is written part by part as [`Form`]'s own algebra builds it, so that the numbers are
/// the same to the bit: [`FormBuf::affine_part`] and [`FormBuf::norm`] append an affine part's
/// terms or a norm (the caller keeps the constant), [`FormBuf::scale_since`] is `Form::scale`
/// and the second half of `Form::plus` on what was appended since a [`FormMark`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FormBuf {
    /// The affine part's terms, in `Form`'s order.
    pub terms: Vec<(VarRef, f64)>,
    /// The affine part's constant.
    pub constant: f64,
    /// Per norm: its weight and the end of its arguments in `args`.
    norms: Vec<(f64, usize)>,
    args: Lins,
}

/// The affine part of a [`FormBuf`] being written: terms go to the form, the constant is kept
/// here for the caller (`Form`'s algebra combines constants in its own order).
pub struct AffinePart<'a> {
    terms: &'a mut Vec<(VarRef, f64)>,
    pub constant: f64,
}

impl LinSink for AffinePart<'_> {
    fn term(&mut self, v: VarRef, c: f64) {
        self.terms.push((v, c));
    }

    fn end(&mut self, constant: f64) {
        self.constant = constant;
    }
}

impl FormBuf {
    pub fn clear(&mut self) {
        self.terms.clear();
        self.constant = 0.0;
        self.norms.clear();
        self.args.clear();
    }

    /// Writes an owned form.
    pub fn set(&mut self, f: &Form) {
        self.clear();
        self.terms.extend_from_slice(&f.affine.terms);
        self.constant = f.affine.constant;
        for (w, a) in &f.norms {
            for l in a {
                self.args.lin(l);
            }
            self.norms.push((*w, self.args.len()));
        }
    }

    pub fn mark(&self) -> FormMark {
        FormMark {
            terms: self.terms.len(),
            norms: self.norms.len(),
        }
    }

    /// Appends an affine part's terms (one function: its constant is the sink's).
    pub fn affine_part(&mut self) -> AffinePart<'_> {
        AffinePart {
            terms: &mut self.terms,
            constant: 0.0,
        }
    }

    /// Appends the norm of the functions `write` writes, with weight 1.
    pub fn norm<T>(&mut self, write: impl FnOnce(&mut Lins) -> Option<T>) -> Option<T> {
        let out = write(&mut self.args)?;
        self.norms.push((1.0, self.args.len()));
        Some(out)
    }

    /// Multiplies the terms and norm weights appended since `m` by `k` (the caller multiplies
    /// their constant).
    pub fn scale_since(&mut self, m: FormMark, k: f64) {
        for t in self.terms.iter_mut().skip(m.terms) {
            t.1 *= k;
        }
        for n in self.norms.iter_mut().skip(m.norms) {
            n.0 *= k;
        }
    }

    /// `Form::scale`: the whole form times `k`.
    pub fn scale(&mut self, k: f64) {
        self.scale_since(FormMark { terms: 0, norms: 0 }, k);
        self.constant *= k;
    }

    /// `self = a + k·b` (`Form::plus`).
    pub fn set_plus(&mut self, a: &FormBuf, b: &FormBuf, k: f64) {
        self.clear();
        self.terms.extend_from_slice(&a.terms);
        self.terms.extend(b.terms.iter().map(|&(v, c)| (v, c * k)));
        self.constant = a.constant + k * b.constant;
        // `weight · 1` is `weight` exactly: `a`'s norms keep theirs.
        for (f, w) in [(a, 1.0), (b, k)] {
            for (i, &(weight, _)) in f.norms.iter().enumerate() {
                for l in f.norm_args(i) {
                    for &(v, c) in l.terms {
                        self.args.term(v, c);
                    }
                    self.args.end(l.constant);
                }
                self.norms.push((weight * w, self.args.len()));
            }
        }
    }

    pub fn norm_count(&self) -> usize {
        self.norms.len()
    }

    /// Norm `i`'s weight.
    pub fn weight(&self, i: usize) -> f64 {
        self.norms.get(i).map_or(0.0, |n| n.0)
    }

    /// Norm `i`'s arguments.
    pub fn norm_args(&self, i: usize) -> impl Iterator<Item = LinRef<'_>> {
        let end = self.norms.get(i).map_or(0, |n| n.1);
        let start = i
            .checked_sub(1)
            .and_then(|j| self.norms.get(j))
            .map_or(0, |n| n.1);
        self.args.range(start..end.max(start))
    }

    /// Every norm enters with a nonnegative weight ([`Form::is_convex`]).
    pub fn is_convex(&self) -> bool {
        self.norms.iter().all(|(c, _)| *c >= 0.0)
    }
}
