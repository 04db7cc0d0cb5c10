//! Dynamics tapes against the reference evaluator: `f` from the tape equals `compiler::analysis::eval` and
//! the symbolic Jacobians `A = ∂f/∂x`, `B = ∂f/∂u` match central finite differences of `eval`,
//! at random points, for the prelude's `point_mass` and `rigid_body` and for user models.

use compiler::analysis::eval::{eval, Point};
use compiler::ir::{
    BinaryOp, Dim, ExprArena, ExprId, Input, Model, Node, Shape, Tensor, UnaryOp, Var,
};
use compiler::tape_build::{build_model_tape, TapeError};
use runtime::tape::{DynamicsEval, DynamicsTape};

const V3: Shape = Shape::Vector(3);
const S: Shape = Shape::Scalar;

/// A model under construction: arena, variables and inputs.
#[derive(Default)]
struct Builder {
    ar: ExprArena,
    states: Vec<Var>,
    controls: Vec<Var>,
    inputs: Vec<Input>,
}

fn var(name: &str, shape: Shape) -> Var {
    Var {
        name: name.to_string(),
        shape,
        dim: Dim::NONE,
        span: dsl::Span::default(),
        doc: None,
    }
}

impl Builder {
    fn state(&mut self, name: &str, shape: Shape) -> ExprId {
        self.states.push(var(name, shape));
        let i = self.states.len() - 1;
        self.ar.intern(Node::State(i), shape, Dim::NONE)
    }

    fn control(&mut self, name: &str, shape: Shape) -> ExprId {
        self.controls.push(var(name, shape));
        let i = self.controls.len() - 1;
        self.ar.intern(Node::Control(i), shape, Dim::NONE)
    }

    fn input(&mut self, name: &str, value: Tensor) -> ExprId {
        let shape = value.shape;
        self.inputs.push(Input {
            name: name.to_string(),
            value,
            dim: Dim::NONE,
            span: dsl::Span::default(),
        });
        let i = self.inputs.len() - 1;
        self.ar.intern(Node::Input(i), shape, Dim::NONE)
    }

    fn c(&mut self, v: f64) -> ExprId {
        self.ar.constant(Tensor::scalar(v), Dim::NONE)
    }

    fn cv(&mut self, v: Vec<f64>) -> ExprId {
        self.ar.constant(Tensor::vector(v), Dim::NONE)
    }

    fn cm(&mut self, rows: usize, cols: usize, data: Vec<f64>) -> ExprId {
        let t = Tensor {
            shape: Shape::Matrix(rows, cols),
            data,
        };
        self.ar.constant(t, Dim::NONE)
    }

    fn un(&mut self, op: UnaryOp, a: ExprId, shape: Shape) -> ExprId {
        self.ar.intern(Node::Unary(op, a), shape, Dim::NONE)
    }

    fn bin(&mut self, op: BinaryOp, a: ExprId, b: ExprId, shape: Shape) -> ExprId {
        self.ar.intern(Node::Binary(op, a, b), shape, Dim::NONE)
    }

    fn model(self, name: &str, dynamics: Vec<ExprId>) -> (ExprArena, Model, Vec<Input>) {
        let spans = vec![dsl::Span::default(); dynamics.len()];
        let model = Model {
            name: name.to_string(),
            states: self.states,
            controls: self.controls,
            dynamics,
            dynamics_spans: spans,
            outputs: Vec::new(),
            span: dsl::Span::default(),
        };
        (self.ar, model, self.inputs)
    }
}

/// The prelude's point mass (LANGUAGE.md §4): der r = v; der v = T / m + g; der m = −α‖T‖.
/// `g` is bound to a constant and `alpha` to a mission input (a tape param).
fn point_mass() -> (ExprArena, Model, Vec<Input>) {
    let mut b = Builder::default();
    let r = b.state("r", V3);
    let _ = r;
    let v = b.state("v", V3);
    let m = b.state("m", S);
    let t = b.control("T", V3);
    let g = b.cv(vec![0.0, 0.0, -3.7114]);
    let alpha = b.input("alpha", Tensor::scalar(5.086e-4));
    let t_over_m = b.bin(BinaryOp::Div, t, m, V3);
    let acc = b.bin(BinaryOp::Add, t_over_m, g, V3);
    let neg_alpha = b.un(UnaryOp::Neg, alpha, S);
    let thrust = b.un(UnaryOp::Norm, t, S);
    let mdot = b.bin(BinaryOp::Mul, neg_alpha, thrust, S);
    b.model("point_mass", vec![v, acc, mdot])
}

/// The prelude's rigid body (Szmuk & Açıkmeşe 2018): states m, r, v, q, w; body-frame thrust T.
/// der m = −α‖T‖; der r = v; der v = rotate(q, T)/m + g; der q = 0.5·omega(w)·q;
/// der w = inv(J)·(cross(r_T, T) − cross(w, J·w)).
fn rigid_body() -> (ExprArena, Model, Vec<Input>) {
    let mut b = Builder::default();
    let m = b.state("m", S);
    let _r = b.state("r", V3);
    let v = b.state("v", V3);
    let q = b.state("q", Shape::Vector(4));
    let w = b.state("w", V3);
    let t = b.control("T", V3);
    let alpha = b.c(0.01);
    let g = b.input("g", Tensor::vector(vec![-1.0, 0.0, 0.0]));
    let j = b.cm(
        3,
        3,
        vec![0.02, 0.001, 0.0, 0.001, 0.015, 0.0, 0.0, 0.0, 0.01],
    );
    let r_t = b.cv(vec![-0.01, 0.0, 0.0]);
    let m33 = Shape::Matrix(3, 3);

    let neg_alpha = b.un(UnaryOp::Neg, alpha, S);
    let thrust = b.un(UnaryOp::Norm, t, S);
    let mdot = b.bin(BinaryOp::Mul, neg_alpha, thrust, S);

    let rot = b.bin(BinaryOp::Rotate, q, t, V3);
    let rot_m = b.bin(BinaryOp::Div, rot, m, V3);
    let vdot = b.bin(BinaryOp::Add, rot_m, g, V3);

    let half = b.c(0.5);
    let om = b.un(UnaryOp::Omega, w, Shape::Matrix(4, 4));
    let half_om = b.bin(BinaryOp::Mul, half, om, Shape::Matrix(4, 4));
    let qdot = b.bin(BinaryOp::Mul, half_om, q, Shape::Vector(4));

    let j_inv = b.un(UnaryOp::Inv, j, m33);
    let torque = b.bin(BinaryOp::Cross, r_t, t, V3);
    let jw = b.bin(BinaryOp::Mul, j, w, V3);
    let gyro = b.bin(BinaryOp::Cross, w, jw, V3);
    let net = b.bin(BinaryOp::Sub, torque, gyro, V3);
    let wdot = b.bin(BinaryOp::Mul, j_inv, net, V3);
    b.model("rigid_body", vec![mdot, v, vdot, qdot, wdot])
}

/// A user model with aerodynamic drag (Szmuk, Açıkmeşe & Berning 2016 shape):
/// der v = T/m + g − 0.5·ρ(h)·S·C_D·‖v‖·v/m, ρ(h) = ρ0·exp(−h/H), h = r.z.
fn drag_model() -> (ExprArena, Model, Vec<Input>) {
    let mut b = Builder::default();
    let r = b.state("r", V3);
    let v = b.state("v", V3);
    let m = b.state("m", S);
    let t = b.control("T", V3);
    let g = b.cv(vec![0.0, 0.0, -9.807]);
    let alpha = b.c(1.0 / (300.0 * 9.807));
    let rho0 = b.input("rho0", Tensor::scalar(1.225));
    let scale_height = b.c(8500.0);
    let area = b.c(10.0);
    let c_d = b.c(1.0);
    let h = b.ar.intern(Node::Select(r, vec![2]), S, Dim::NONE);
    let neg_h = b.un(UnaryOp::Neg, h, S);
    let ratio = b.bin(BinaryOp::Div, neg_h, scale_height, S);
    let e = b.un(UnaryOp::Exp, ratio, S);
    let rho = b.bin(BinaryOp::Mul, rho0, e, S);
    let half = b.c(0.5);
    let k = b.bin(BinaryOp::Mul, half, rho, S);
    let k = b.bin(BinaryOp::Mul, k, area, S);
    let k = b.bin(BinaryOp::Mul, k, c_d, S);
    let speed = b.un(UnaryOp::Norm, v, S);
    let k = b.bin(BinaryOp::Mul, k, speed, S);
    let kv = b.bin(BinaryOp::Mul, k, v, V3);
    let drag = b.bin(BinaryOp::Div, kv, m, V3);
    let t_over_m = b.bin(BinaryOp::Div, t, m, V3);
    let acc = b.bin(BinaryOp::Add, t_over_m, g, V3);
    let vdot = b.bin(BinaryOp::Sub, acc, drag, V3);
    let neg_alpha = b.un(UnaryOp::Neg, alpha, S);
    let thrust = b.un(UnaryOp::Norm, t, S);
    let mdot = b.bin(BinaryOp::Mul, neg_alpha, thrust, S);
    b.model("drag", vec![v, vdot, mdot])
}

/// A model using every other lowering path: dot, skew, dcm, transpose, matrix·matrix, stack,
/// select, pow, atan2, min, max, abs, sqrt, ln, sin, cos, tan, asin, acos and time.
fn kitchen_sink() -> (ExprArena, Model, Vec<Input>) {
    let mut b = Builder::default();
    let x = b.state("x", V3);
    let q = b.state("q", Shape::Vector(4));
    let s = b.state("s", S);
    let u = b.control("u", Shape::Vector(2));
    let k = b.input("k", Tensor::vector(vec![0.7, -0.2, 1.3]));
    let time = b.ar.intern(Node::Time, S, Dim::NONE);
    let m33 = Shape::Matrix(3, 3);

    // der x = transpose(dcm(q)) · skew(k) · x + [atan2(u0, u1), min(s, u0), max(x.y, t)]
    let d = b.un(UnaryOp::Dcm, q, m33);
    let dt = b.un(UnaryOp::Transpose, d, m33);
    let sk = b.un(UnaryOp::Skew, k, m33);
    let prod = b.bin(BinaryOp::Mul, dt, sk, m33);
    let px = b.bin(BinaryOp::Mul, prod, x, V3);
    let u0 = b.ar.intern(Node::Select(u, vec![0]), S, Dim::NONE);
    let u1 = b.ar.intern(Node::Select(u, vec![1]), S, Dim::NONE);
    let xy = b.ar.intern(Node::Select(x, vec![1]), S, Dim::NONE);
    let a0 = b.bin(BinaryOp::Atan2, u0, u1, S);
    let a1 = b.bin(BinaryOp::Min, s, u0, S);
    let a2 = b.bin(BinaryOp::Max, xy, time, S);
    let st = b.ar.intern(Node::Stack(vec![a0, a1, a2]), V3, Dim::NONE);
    let xdot = b.bin(BinaryOp::Add, px, st, V3);

    // der q = sin(q)·dot(x, k) − abs(q)/3 + cos(s)
    let sq = b.un(UnaryOp::Sin, q, Shape::Vector(4));
    let dot = b.bin(BinaryOp::Dot, x, k, S);
    let t1 = b.bin(BinaryOp::Mul, sq, dot, Shape::Vector(4));
    let aq = b.un(UnaryOp::Abs, q, Shape::Vector(4));
    let three = b.c(3.0);
    let t2 = b.bin(BinaryOp::Div, aq, three, Shape::Vector(4));
    let cs = b.un(UnaryOp::Cos, s, S);
    let t3 = b.bin(BinaryOp::Sub, t1, t2, Shape::Vector(4));
    let qdot = b.bin(BinaryOp::Add, t3, cs, Shape::Vector(4));

    // der s = sqrt(s)^1.5 + ln(s)·tan(u1) + asin(x.y / 4) − acos(u0 / 5) + s^2
    let rt = b.un(UnaryOp::Sqrt, s, S);
    let e15 = b.c(1.5);
    let p1 = b.bin(BinaryOp::Pow, rt, e15, S);
    let ls = b.un(UnaryOp::Ln, s, S);
    let tu = b.un(UnaryOp::Tan, u1, S);
    let p2 = b.bin(BinaryOp::Mul, ls, tu, S);
    let four = b.c(4.0);
    let xy4 = b.bin(BinaryOp::Div, xy, four, S);
    let p3 = b.un(UnaryOp::Asin, xy4, S);
    let five = b.c(5.0);
    let u05 = b.bin(BinaryOp::Div, u0, five, S);
    let p4 = b.un(UnaryOp::Acos, u05, S);
    let two = b.c(2.0);
    let p5 = b.bin(BinaryOp::Pow, s, two, S);
    let sum = b.bin(BinaryOp::Add, p1, p2, S);
    let sum = b.bin(BinaryOp::Add, sum, p3, S);
    let sum = b.bin(BinaryOp::Sub, sum, p4, S);
    let sdot = b.bin(BinaryOp::Add, sum, p5, S);
    b.model("kitchen_sink", vec![xdot, qdot, sdot])
}

/// xorshift64*: deterministic random points without a dependency.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        lo + (hi - lo) * (r >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Splits flat values into tensors of the variables' shapes.
fn tensors(vars: &[Var], flat: &[f64]) -> Vec<Tensor> {
    let mut at = 0;
    vars.iter()
        .map(|v| {
            let n = v.shape.len();
            let t = Tensor {
                shape: v.shape,
                data: flat[at..at + n].to_vec(),
            };
            at += n;
            t
        })
        .collect()
}

/// `f` by the reference evaluator, flattened in state order.
fn eval_f(
    ar: &ExprArena,
    model: &Model,
    inputs: &[Input],
    x: &[f64],
    u: &[f64],
    t: f64,
) -> Vec<f64> {
    let states = tensors(&model.states, x);
    let controls = tensors(&model.controls, u);
    let ins: Vec<Tensor> = inputs.iter().map(|i| i.value.clone()).collect();
    let at = Point {
        states: &states,
        controls: &controls,
        t,
        tf: 0.0,
        inputs: &ins,
    };
    model
        .dynamics
        .iter()
        .flat_map(|&d| eval(ar, d, &at).expect("eval").data)
        .collect()
}

/// A sample point: each state/control component drawn from its range.
type Sampler = fn(&mut Rng, &mut Vec<f64>, &mut Vec<f64>);

/// Compares tape against `eval` at 20 random points: f to 1e-12 relative, A and B to central
/// differences within 1e-6 relative (to the entry, or to 1e-6 of the row's largest entry).
fn check(name: &str, (ar, model, inputs): (ExprArena, Model, Vec<Input>), sample: Sampler) {
    let tape = build_model_tape(&ar, &model, &inputs).unwrap_or_else(|e| panic!("{name}: {e}"));
    let (n, m) = (tape.n_x(), tape.n_u());
    let p: Vec<f64> = inputs.iter().flat_map(|i| i.value.data.clone()).collect();
    let mut ev = DynamicsEval::new(&tape);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut worst_f, mut worst_jac) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        let (mut x, mut u) = (Vec::new(), Vec::new());
        sample(&mut rng, &mut x, &mut u);
        assert_eq!((x.len(), u.len()), (n, m), "{name}: sampler dimensions");
        let t = rng.uniform(0.0, 5.0);
        ev.eval(&tape, &x, &u, &p, t);
        let f = eval_f(&ar, &model, &inputs, &x, &u, t);
        for (i, (a, b)) in ev.f().iter().zip(&f).enumerate() {
            worst_f = worst_f.max((a - b).abs() / b.abs().max(1e-300));
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
                "{name}: f[{i}] tape {a} vs eval {b}"
            );
        }
        // Central differences column by column, over x then u, Richardson-extrapolated
        // (fourth order) so that truncation and rounding both stay far below 1e-6.
        let mut fd = vec![0.0; n * (n + m)];
        for col in 0..n + m {
            let base = if col < n { x[col] } else { u[col - n] };
            let h = 1e-3 * base.abs().max(1.0);
            let at = |step: f64| {
                let (mut xs, mut us) = (x.clone(), u.clone());
                if col < n {
                    xs[col] += step;
                } else {
                    us[col - n] += step;
                }
                eval_f(&ar, &model, &inputs, &xs, &us, t)
            };
            let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
            for i in 0..n {
                let d = 8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i]);
                fd[i * (n + m) + col] = d / (12.0 * h);
            }
        }
        for i in 0..n {
            let row = &fd[i * (n + m)..(i + 1) * (n + m)];
            let scale = row.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for (col, &want) in row.iter().enumerate() {
                let sym = if col < n {
                    ev.a()[i * n + col]
                } else {
                    ev.b()[i * m + col - n]
                };
                let tol = 1e-6 * want.abs().max(sym.abs()).max(1e-6 * scale);
                worst_jac = worst_jac.max((sym - want).abs() / (tol / 1e-6));
                assert!(
                    (sym - want).abs() <= tol,
                    "{name}: d f[{i}] / d in[{col}]: symbolic {sym:e} vs central difference {want:e}"
                );
                let structural = if col < n {
                    tape.a_sparsity()[i * n + col]
                } else {
                    tape.b_sparsity()[i * m + col - n]
                };
                assert!(structural || sym == 0.0, "{name}: structural zero is {sym}");
            }
        }
    }
    println!(
        "{name}: {} tape ops; worst relative error f {worst_f:.1e}, Jacobian {worst_jac:.1e}",
        tape.tape().ops().len()
    );
}

fn nonzeros(tape: &DynamicsTape) -> (usize, usize) {
    let count = |p: &[bool]| p.iter().filter(|&&b| b).count();
    (count(tape.a_sparsity()), count(tape.b_sparsity()))
}

#[test]
fn point_mass_jacobians_match_finite_differences() {
    check("point_mass", point_mass(), |rng, x, u| {
        x.extend((0..3).map(|_| rng.uniform(-2000.0, 2000.0)));
        x.extend((0..3).map(|_| rng.uniform(-100.0, 100.0)));
        x.push(rng.uniform(1505.0, 1905.0));
        u.extend((0..3).map(|_| rng.uniform(-8000.0, 8000.0)));
    });
}

#[test]
fn point_mass_sparsity_is_structural() {
    let (ar, model, inputs) = point_mass();
    let tape = build_model_tape(&ar, &model, &inputs).unwrap();
    // A: ṙ = v (3 ones), v̇ = T/m + g depends on m (3); ṁ on nothing in x.
    // B: v̇ on T (3, diagonal), ṁ on T (3).
    assert_eq!(nonzeros(&tape), (6, 6));
    assert!(!tape.time_varying());
    let names: Vec<&str> = tape.states().iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["r", "v", "m"]);
    assert_eq!(tape.states()[2].offset, 6);
    assert_eq!(tape.params()[0].name, "alpha");
}

#[test]
fn point_mass_thrust_norm_has_a_finite_subgradient_at_zero() {
    let (ar, model, inputs) = point_mass();
    let tape = build_model_tape(&ar, &model, &inputs).unwrap();
    let mut ev = DynamicsEval::new(&tape);
    let x = [0.0, 0.0, 100.0, 0.0, 0.0, -1.0, 1800.0];
    ev.eval(&tape, &x, &[0.0; 3], &[5.086e-4], 0.0);
    assert!(ev.b().iter().all(|b| b.is_finite()));
    assert_eq!(
        &ev.b()[6 * 3..],
        &[0.0, 0.0, 0.0],
        "∂ṁ/∂T at T = 0 is the subgradient 0"
    );
}

fn unit_quaternion(rng: &mut Rng) -> [f64; 4] {
    let q = [0; 4].map(|_| rng.uniform(-1.0, 1.0));
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}

#[test]
fn rigid_body_jacobians_match_finite_differences() {
    check("rigid_body", rigid_body(), |rng, x, u| {
        x.push(rng.uniform(1.0, 2.0));
        x.extend((0..6).map(|_| rng.uniform(-4.0, 4.0)));
        x.extend(unit_quaternion(rng));
        x.extend((0..3).map(|_| rng.uniform(-1.0, 1.0)));
        u.extend((0..3).map(|_| rng.uniform(-5.0, 5.0)));
    });
    let (ar, model, inputs) = rigid_body();
    let tape = build_model_tape(&ar, &model, &inputs).unwrap();
    assert_eq!((tape.n_x(), tape.n_u(), tape.n_p()), (14, 3, 3));
}

#[test]
fn drag_model_jacobians_match_finite_differences() {
    check("drag", drag_model(), |rng, x, u| {
        x.extend([rng.uniform(-500.0, 500.0), rng.uniform(-500.0, 500.0)]);
        x.push(rng.uniform(0.0, 3000.0));
        x.extend((0..3).map(|_| rng.uniform(-80.0, 80.0)));
        x.push(rng.uniform(10000.0, 15000.0));
        u.extend((0..3).map(|_| rng.uniform(-2.5e5, 2.5e5)));
    });
}

#[test]
fn every_lowering_path_matches_eval_and_finite_differences() {
    check("kitchen_sink", kitchen_sink(), |rng, x, u| {
        // Stay clear of the kinks of abs(q) and min(s, u0), where differences are meaningless.
        x.extend((0..3).map(|_| rng.uniform(-2.0, 2.0)));
        let q = loop {
            let q = unit_quaternion(rng);
            if q.iter().all(|c| c.abs() > 0.05) {
                break q;
            }
        };
        x.extend(q);
        let s = rng.uniform(0.5, 2.0);
        x.push(s);
        let u0 = loop {
            let u0 = rng.uniform(-2.0, 2.0);
            if (u0 - s).abs() > 0.05 {
                break u0;
            }
        };
        u.extend([u0, rng.uniform(0.2, 1.2)]);
    });
    let (ar, model, inputs) = kitchen_sink();
    assert!(build_model_tape(&ar, &model, &inputs)
        .unwrap()
        .time_varying());
}

#[test]
fn trajectory_operators_and_tf_are_rejected_in_dynamics() {
    let mut b = Builder::default();
    let x = b.state("x", S);
    let tf = b.ar.intern(Node::FinalTime, S, Dim::NONE);
    let rhs = b.bin(BinaryOp::Mul, x, tf, S);
    let (ar, model, inputs) = b.model("bad", vec![rhs]);
    assert!(matches!(
        build_model_tape(&ar, &model, &inputs),
        Err(TapeError::Unsupported { what: "tf", .. })
    ));

    let mut b = Builder::default();
    let x = b.state("x", V3);
    let u = b.control("u", V3);
    let w = b.input("W", Tensor::vector(vec![1.0; 9]));
    // inv of an input (not a constant) and a der of the wrong shape.
    let inv = b.un(UnaryOp::Inv, w, Shape::Matrix(3, 3));
    let rhs = b.bin(BinaryOp::Mul, inv, u, V3);
    let (ar, model, inputs) = b.model("bad", vec![rhs]);
    assert!(matches!(
        build_model_tape(&ar, &model, &inputs),
        Err(TapeError::Inverse { .. })
    ));
    let mut b = Builder::default();
    let _ = b.state("x", V3);
    let s = b.c(1.0);
    let (ar, model, inputs) = b.model("bad", vec![s]);
    let _ = x;
    assert!(matches!(
        build_model_tape(&ar, &model, &inputs),
        Err(TapeError::DerShape {
            state: 0,
            expected: 3,
            got: 1
        })
    ));
}

#[test]
fn shared_subexpressions_are_one_slot() {
    // rigid_body: 1/m (or T/m) and the DCM entries are computed once for f and reused by A, B.
    let (ar, model, inputs) = rigid_body();
    let tape = build_model_tape(&ar, &model, &inputs).unwrap();
    let ops = tape.tape().ops();
    let sqrt_count = ops
        .iter()
        .filter(|op| matches!(op, runtime::tape::Op::Sqrt(_)))
        .count();
    assert_eq!(sqrt_count, 1, "‖T‖ is one slot for ṁ and its Jacobian");
    assert!(ops.len() < 400, "tape has {} ops", ops.len());
}

/// A mission around the rigid body, as `check` would produce it.
fn rigid_body_mission() -> compiler::ir::Mission {
    use compiler::ir::{
        Convexify, Grid, Horizon, Mission, SolverSettings, SuccessiveSettings, TimeOfFlight,
    };
    let (exprs, model, inputs) = rigid_body();
    Mission {
        name: "szmuk2018".to_string(),
        doc: None,
        span: dsl::Span::default(),
        exprs,
        model,
        up: 0,
        inputs,
        constraints: Vec::new(),
        objectives: Vec::new(),
        horizon: Horizon {
            grid: Grid::Nodes(50),
            time: TimeOfFlight::Free {
                guess: 3.0,
                bounds: None,
            },
            method: None,
            span: dsl::Span::default(),
        },
        convexify: Convexify::Successive(SuccessiveSettings::default()),
        solver: SolverSettings::default(),
        guess: Vec::new(),
        nondimensional: true,
    }
}

/// The compiler's rigid-body tape drives the runtime's FOH discretization: the affine model
/// reproduces the propagated state at the reference, and the tape survives a JSON round trip
/// (emitted solver crates embed it).
#[test]
fn mission_tape_discretizes_and_serializes() {
    use compiler::tape_build::build_dynamics_tape;
    use runtime::foh::{Discretizer, FohSettings};
    let mission = rigid_body_mission();
    let tape = build_dynamics_tape(&mission).unwrap();
    let json = serde_json::to_string(&tape).unwrap();
    let back: DynamicsTape = serde_json::from_str(&json).unwrap();
    assert_eq!(back, tape);

    let nodes = 10;
    let mut x = Vec::new();
    let mut u = Vec::new();
    for k in 0..nodes {
        let s = k as f64 / (nodes - 1) as f64;
        let half_angle = 0.2 * s;
        x.push(2.0 - 0.1 * s);
        x.extend([4.0 - 4.0 * s, 4.0 - 3.0 * s, 0.0, -1.0, -4.0 + 3.0 * s, 0.0]);
        x.extend([half_angle.cos(), 0.0, 0.0, half_angle.sin()]);
        x.extend([0.0, 0.05, 0.1 * s]);
        u.extend([3.0 - s, 0.1, -0.2 * s]);
    }
    let p: Vec<f64> = mission
        .inputs
        .iter()
        .flat_map(|i| i.value.data.clone())
        .collect();
    let sigma = 3.0;
    let mut disc = Discretizer::new(&back, nodes, FohSettings::default()).unwrap();
    let dd = disc.discretize(&x, &u, sigma, &p).unwrap();
    let mut pred = [0.0; 14];
    for k in 0..nodes - 1 {
        dd.predict(
            k,
            &x[14 * k..14 * (k + 1)],
            &u[3 * k..3 * (k + 1)],
            &u[3 * (k + 1)..3 * (k + 2)],
            sigma,
            &mut pred,
        );
        for (a, b) in pred.iter().zip(dd.x_next(k)) {
            assert!((a - b).abs() < 1e-10, "interval {k}: {a} vs {b}");
        }
    }
}
