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
