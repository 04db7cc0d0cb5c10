//! Dependency flags of expression nodes (which states, controls and time-like values they use).

use crate::ir::{ExprArena, ExprId, Node};

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Deps {
    /// Bit `i`: state `i` appears (anywhere, also inside `initial`/`final`).
    pub states: u64,
    /// Bit `i`: control `i` appears.
    pub controls: u64,
    /// `t` or `tau` appears.
    pub time: bool,
    /// `tf` appears.
    pub tf: bool,
    /// A state, control, `t` or `tau` at the current node (outside `initial`/`final`).
    pub current: bool,
    /// `integral` or `rate` appears.
    pub aggregate: bool,
    /// `initial` or `final` appears.
    pub endpoint: bool,
}

impl Deps {
    fn join(self, o: Deps) -> Deps {
        Deps {
            states: self.states | o.states,
            controls: self.controls | o.controls,
            time: self.time || o.time,
            tf: self.tf || o.tf,
            current: self.current || o.current,
            aggregate: self.aggregate || o.aggregate,
            endpoint: self.endpoint || o.endpoint,
        }
    }

    /// Depends on inputs and constants only (a parameter).
    pub fn is_param(self) -> bool {
        self.states == 0 && self.controls == 0 && !self.time && !self.tf && !self.aggregate
    }

    pub fn uses_state(self, i: usize) -> bool {
        i < 64 && self.states & (1 << i) != 0
    }

    pub fn uses_control(self, i: usize) -> bool {
        i < 64 && self.controls & (1 << i) != 0
    }
}

/// The flags of every node, by id (children come first in an arena, so one pass suffices).
pub fn all(arena: &ExprArena) -> Vec<Deps> {
    let mut out: Vec<Deps> = Vec::with_capacity(arena.len());
    for (_, data) in arena.iter() {
        let get = |e: &ExprId, out: &Vec<Deps>| out.get(e.0 as usize).copied().unwrap_or_default();
        let d = match &data.node {
            Node::Const(_) | Node::Input(_) => Deps::default(),
            Node::State(i) => Deps {
                states: if *i < 64 { 1 << i } else { 0 },
                current: true,
                ..Deps::default()
            },
            Node::Control(i) => Deps {
                controls: if *i < 64 { 1 << i } else { 0 },
                current: true,
                ..Deps::default()
            },
            Node::Time | Node::NormalizedTime => Deps {
                time: true,
                current: true,
                ..Deps::default()
            },
            Node::FinalTime => Deps {
                tf: true,
                ..Deps::default()
            },
            Node::Unary(_, a) | Node::Table(_, a) => get(a, &out),
            Node::Binary(_, a, b) => get(a, &out).join(get(b, &out)),
            Node::Select(a, _) => get(a, &out),
            Node::Stack(items) => items
                .iter()
                .fold(Deps::default(), |acc, e| acc.join(get(e, &out))),
            Node::Initial(a) | Node::Final(a) => Deps {
                current: false,
                endpoint: true,
                ..get(a, &out)
            },
            Node::Integral(a) | Node::Rate(a) => Deps {
                current: false,
                aggregate: true,
                ..get(a, &out)
            },
        };
        out.push(d);
    }
    out
}
