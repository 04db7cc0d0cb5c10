//! Hand-built IR for tests that must not wait for the checker: the Açıkmeşe & Ploen (2007)
//! point-mass missions, built node by node with `ExprArena::intern`.

use dsl::Span;

use crate::ir::*;

pub struct B {
    pub ar: ExprArena,
}

impl B {
    pub fn c(&mut self, x: f64) -> ExprId {
        self.ar.constant(Tensor::scalar(x), Dim::NONE)
    }
    pub fn cv(&mut self, v: [f64; 3]) -> ExprId {
        self.ar.constant(Tensor::vector(v.to_vec()), Dim::NONE)
    }
    pub fn n(&mut self, node: Node, shape: Shape) -> ExprId {
        self.ar.intern(node, shape, Dim::NONE)
    }
    pub fn bin(&mut self, op: BinaryOp, a: ExprId, b: ExprId) -> ExprId {
        let sa = self.ar.shape(a);
        let sb = self.ar.shape(b);
        let shape = match op {
            BinaryOp::Dot => Shape::Scalar,
            _ if sa == Shape::Scalar => sb,
            _ => sa,
        };
        self.n(Node::Binary(op, a, b), shape)
    }
    pub fn un(&mut self, op: UnaryOp, a: ExprId) -> ExprId {
        let shape = match op {
            UnaryOp::Norm => Shape::Scalar,
            _ => self.ar.shape(a),
        };
        self.n(Node::Unary(op, a), shape)
    }
    pub fn sel(&mut self, a: ExprId, ix: &[usize]) -> ExprId {
        let shape = if ix.len() == 1 {
            Shape::Scalar
        } else {
            Shape::Vector(ix.len())
        };
        self.n(Node::Select(a, ix.to_vec()), shape)
    }
    pub fn fin(&mut self, a: ExprId) -> ExprId {
        let s = self.ar.shape(a);
        self.n(Node::Final(a), s)
    }
    pub fn init(&mut self, a: ExprId) -> ExprId {
        let s = self.ar.shape(a);
        self.n(Node::Initial(a), s)
    }
}

fn var(name: &str, shape: Shape) -> Var {
    Var {
        name: name.into(),
        shape,
        dim: Dim::NONE,
        span: Span::default(),
        doc: None,
    }
}

fn cmp(lhs: ExprId, rel: Relation, rhs: ExprId, at: At) -> Constraint {
    Constraint {
        expr: ConstraintExpr::Compare { lhs, rel, rhs },
        at,
        span: Span::default(),
        inlined_from: None,
    }
}

/// Parameters of an A&P-style case (x up).
pub struct Case {
    pub r0: [f64; 3],
    pub v0: [f64; 3],
    pub m_wet: f64,
    pub m_dry: f64,
    pub rho1: f64,
    pub rho2: f64,
    pub alpha: f64,
    pub g: f64,
    /// Glide slope angle from the horizontal (None: no glide slope).
    pub glide: Option<f64>,
    pub altitude_nonneg: bool,
    pub vertical_final_thrust: bool,
    /// `pointing(T, θ)`: `dot(T, up) >= cos θ · norm(T)`.
    pub pointing: Option<f64>,
    pub speed_max: Option<f64>,
    pub time: TimeOfFlight,
    pub grid: Grid,
    /// Blackmore 2010: minimize landing error, then fuel; final position free but altitude.
    pub landing_error: bool,
}

pub fn fig7() -> Case {
    let cant = 27f64.to_radians();
    Case {
        r0: [1500.0, 0.0, 2000.0],
        v0: [-75.0, 0.0, 100.0],
        m_wet: 1905.0,
        m_dry: 1505.0,
        rho1: 6.0 * 0.3 * 3100.0 * cant.cos(),
        rho2: 6.0 * 0.8 * 3100.0 * cant.cos(),
        alpha: 1.0 / (225.0 * 9.807 * cant.cos()),
        g: 3.7114,
        glide: Some(4f64.to_radians()),
        altitude_nonneg: false,
        vertical_final_thrust: false,
        pointing: None,
        speed_max: None,
        time: TimeOfFlight::Search {
            lo: 20.0,
            hi: 150.0,
        },
        grid: Grid::Step(1.0),
        landing_error: false,
    }
}

pub fn mission(c: &Case) -> Mission {
    let mut b = B {
        ar: ExprArena::default(),
    };
    let v3 = Shape::Vector(3);
    let r = b.n(Node::State(0), v3);
    let v = b.n(Node::State(1), v3);
    let m = b.n(Node::State(2), Shape::Scalar);
    let t = b.n(Node::Control(0), v3);
    let g = b.cv([-c.g, 0.0, 0.0]);
    let tm = b.bin(BinaryOp::Div, t, m);
    let dv = b.bin(BinaryOp::Add, tm, g);
    let alpha = b.c(c.alpha);
    let nt = b.un(UnaryOp::Norm, t);
    let an = b.bin(BinaryOp::Mul, alpha, nt);
    let dm = b.un(UnaryOp::Neg, an);
    let r0 = b.n(Node::Input(0), v3);
    let v0 = b.n(Node::Input(1), v3);
    let mw = b.c(c.m_wet);
    let md = b.c(c.m_dry);
    let zero3 = b.cv([0.0; 3]);
    let mut cons = vec![
        cmp(r, Relation::Eq, r0, At::Initial),
        cmp(v, Relation::Eq, v0, At::Initial),
        cmp(m, Relation::Eq, mw, At::Initial),
        cmp(v, Relation::Eq, zero3, At::Final),
        cmp(m, Relation::Ge, md, At::Final),
    ];
    if c.landing_error {
        let alt = b.sel(r, &[0]);
        let z = b.c(0.0);
        cons.push(cmp(alt, Relation::Eq, z, At::Final));
    } else {
        cons.push(cmp(r, Relation::Eq, zero3, At::Final));
    }
    let lo = b.c(c.rho1);
    let hi = b.c(c.rho2);
    cons.push(Constraint {
        expr: ConstraintExpr::Between { value: nt, lo, hi },
        at: At::Path(Window::WHOLE),
        span: Span::default(),
        inlined_from: None,
    });
    if let Some(angle) = c.glide {
        let rf = b.fin(r);
        let d = b.bin(BinaryOp::Sub, r, rf);
        let alt = b.sel(d, &[0]);
        let hor = b.sel(d, &[1, 2]);
        let nh = b.un(UnaryOp::Norm, hor);
        let k = b.c(angle.tan());
        let rhs = b.bin(BinaryOp::Mul, k, nh);
        cons.push(cmp(alt, Relation::Ge, rhs, At::Path(Window::WHOLE)));
    }
    if c.altitude_nonneg {
        let alt = b.sel(r, &[0]);
        let z = b.c(0.0);
        cons.push(cmp(alt, Relation::Ge, z, At::Path(Window::WHOLE)));
    }
    if c.vertical_final_thrust {
        let tf = b.fin(t);
        let h = b.sel(tf, &[1, 2]);
        let z2 = b.ar.constant(Tensor::vector(vec![0.0, 0.0]), Dim::NONE);
        cons.push(cmp(h, Relation::Eq, z2, At::Path(Window::WHOLE)));
    }
    if let Some(theta) = c.pointing {
        let up = b.cv([1.0, 0.0, 0.0]);
        let d = b.bin(BinaryOp::Dot, t, up);
        let k = b.c(theta.cos());
        let rhs = b.bin(BinaryOp::Mul, k, nt);
        cons.push(cmp(d, Relation::Ge, rhs, At::Path(Window::WHOLE)));
    }
    if let Some(vmax) = c.speed_max {
        let nv = b.un(UnaryOp::Norm, v);
        let k = b.c(vmax);
        cons.push(cmp(nv, Relation::Le, k, At::Path(Window::WHOLE)));
    }
    let mi = b.init(m);
    let mf = b.fin(m);
    let fuel = b.bin(BinaryOp::Sub, mi, mf);
    let mut objectives = Vec::new();
    if c.landing_error {
        let rf = b.fin(r);
        let h = b.sel(rf, &[1, 2]);
        let e = b.un(UnaryOp::Norm, h);
        objectives.push(Objective {
            sense: Sense::Minimize,
            value: e,
            span: Span::default(),
        });
    }
    objectives.push(Objective {
        sense: Sense::Minimize,
        value: fuel,
        span: Span::default(),
    });
    let model = Model {
        name: "point_mass".into(),
        states: vec![var("r", v3), var("v", v3), var("m", Shape::Scalar)],
        controls: vec![var("T", v3)],
        dynamics: vec![v, dv, dm],
        dynamics_spans: vec![Span::default(); 3],
        outputs: vec![Output {
            name: "fuel".into(),
            value: fuel,
            kind: OutputKind::Scalar,
            dim: Dim {
                length: 0,
                mass: 1,
                time: 0,
            },
            span: Span::default(),
        }],
        span: Span::default(),
    };
    Mission {
        name: "Test".into(),
        doc: None,
        span: Span::default(),
        exprs: b.ar,
        model,
        up: 0,
        inputs: vec![
            Input {
                name: "r0".into(),
                value: Tensor::vector(c.r0.to_vec()),
                dim: Dim::NONE,
                span: Span::default(),
            },
            Input {
                name: "v0".into(),
                value: Tensor::vector(c.v0.to_vec()),
                dim: Dim::NONE,
                span: Span::default(),
            },
        ],
        constraints: cons,
        objectives,
        horizon: Horizon {
            grid: c.grid,
            time: c.time,
            method: None,
            span: Span::default(),
        },
        convexify: Convexify::Lossless,
        solver: SolverSettings::default(),
        guess: Vec::new(),
        nondimensional: false,
    }
}
