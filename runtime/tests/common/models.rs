//! The prelude's `point_mass` and `rigid_body` (compiler/src/prelude.descent) as dynamics
//! tapes, built by hand with `TapeBuilder` so that the runtime's tests and benches need no
//! compiler: the same equations the compiler's `tape_build` lowers (Açıkmeşe & Ploen 2007,
//! Eqs. 1–3; Szmuk & Açıkmeşe 2018, Eq. 5), params bound as constants.

#![allow(dead_code)]

use runtime::tape::{DynamicsTape, Slot, TapeBuilder, VarLayout};

fn blocks(v: &[(&str, usize)]) -> Vec<VarLayout> {
    let mut offset = 0;
    v.iter()
        .map(|&(name, len)| {
            let b = VarLayout {
                name: name.into(),
                offset,
                len,
            };
            offset += len;
            b
        })
        .collect()
}

fn norm(b: &mut TapeBuilder, v: [Slot; 3]) -> Slot {
    let sq: Vec<Slot> = v.iter().map(|&c| b.mul(c, c)).collect();
    let s = b.sum(&sq);
    b.sqrt(s)
}

/// `point_mass(g, alpha)`: states r, v, m; control T (inertial).
pub fn point_mass(g: [f64; 3], alpha: f64) -> DynamicsTape {
    let mut b = TapeBuilder::new(7, 3, 0);
    let r: Vec<Slot> = (0..3).map(|i| b.state(i)).collect();
    let v: Vec<Slot> = (3..6).map(|i| b.state(i)).collect();
    let m = b.state(6);
    let t = [b.control(0), b.control(1), b.control(2)];
    let _ = r;
    let mut f = v.clone();
    for i in 0..3 {
        let a = b.div(t[i], m);
        let gi = b.constant(g[i]);
        f.push(b.add(a, gi));
    }
    let n = norm(&mut b, t);
    let k = b.constant(-alpha);
    f.push(b.mul(k, n));
    let mut tape = b.dynamics(&f).unwrap();
    tape.set_layout(
        blocks(&[("r", 3), ("v", 3), ("m", 1)]),
        blocks(&[("T", 3)]),
        Vec::new(),
    )
    .unwrap();
    tape
}

/// `rigid_body(g, alpha, J = diag(j), r_T)`: states m, r, v, q (scalar first, body →
/// inertial), w (body rates); control T in the body frame.
pub fn rigid_body(g: [f64; 3], alpha: f64, j: [f64; 3], r_t: [f64; 3]) -> DynamicsTape {
    let mut b = TapeBuilder::new(14, 3, 0);
    let m = b.state(0);
    let v = [b.state(4), b.state(5), b.state(6)];
    let [qw, qx, qy, qz] = [b.state(7), b.state(8), b.state(9), b.state(10)];
    let w = [b.state(11), b.state(12), b.state(13)];
    let t = [b.control(0), b.control(1), b.control(2)];
    let mut f = Vec::with_capacity(14);
    // der m = −α‖T‖
    let n = norm(&mut b, t);
    let k = b.constant(-alpha);
    f.push(b.mul(k, n));
    // der r = v
    f.extend(v);
    // der v = R(q) T / m + g, R the DCM of q (body → inertial).
    let two = b.constant(2.0);
    let one = b.one();
    let sq = |b: &mut TapeBuilder, a: Slot, c: Slot| {
        let a2 = b.mul(a, a);
        let c2 = b.mul(c, c);
        let s = b.add(a2, c2);
        let s = b.mul(two, s);
        b.sub(one, s)
    };
    let d00 = sq(&mut b, qy, qz);
    let d11 = sq(&mut b, qx, qz);
    let d22 = sq(&mut b, qx, qy);
    let off = |b: &mut TapeBuilder, a: Slot, c: Slot, e: Slot, h: Slot, plus: bool| {
        let p = b.mul(a, c);
        let q = b.mul(e, h);
        let s = if plus { b.add(p, q) } else { b.sub(p, q) };
        b.mul(two, s)
    };
    let rot = [
        [
            d00,
            off(&mut b, qx, qy, qw, qz, false),
            off(&mut b, qx, qz, qw, qy, true),
        ],
        [
            off(&mut b, qx, qy, qw, qz, true),
            d11,
            off(&mut b, qy, qz, qw, qx, false),
        ],
        [
            off(&mut b, qx, qz, qw, qy, false),
            off(&mut b, qy, qz, qw, qx, true),
            d22,
        ],
    ];
    for i in 0..3 {
        let terms: Vec<Slot> = (0..3).map(|c| b.mul(rot[i][c], t[c])).collect();
        let rt = b.sum(&terms);
        let a = b.div(rt, m);
        let gi = b.constant(g[i]);
        f.push(b.add(a, gi));
    }
    // der q = ½ Ω(w) q
    let half = b.constant(0.5);
    let q = [qw, qx, qy, qz];
    let (nx, ny, nz) = (b.neg(w[0]), b.neg(w[1]), b.neg(w[2]));
    let zero = b.zero();
    let omega = [
        [zero, nx, ny, nz],
        [w[0], zero, w[2], ny],
        [w[1], nz, zero, w[0]],
        [w[2], w[1], nx, zero],
    ];
    for row in omega {
        let terms: Vec<Slot> = (0..4).map(|c| b.mul(row[c], q[c])).collect();
        let s = b.sum(&terms);
        f.push(b.mul(half, s));
    }
    // der w = J⁻¹ (r_T × T − w × J w), J diagonal.
    let rt = r_t.map(|c| b.constant(c));
    let jc = j.map(|c| b.constant(c));
    let jw = [b.mul(jc[0], w[0]), b.mul(jc[1], w[1]), b.mul(jc[2], w[2])];
    let cross = |b: &mut TapeBuilder, a: [Slot; 3], c: [Slot; 3]| {
        [0, 1, 2].map(|i| {
            let (p, q) = ((i + 1) % 3, (i + 2) % 3);
            let x = b.mul(a[p], c[q]);
            let y = b.mul(a[q], c[p]);
            b.sub(x, y)
        })
    };
    let torque = cross(&mut b, rt, t);
    let gyro = cross(&mut b, w, jw);
    for i in 0..3 {
        let net = b.sub(torque[i], gyro[i]);
        f.push(b.div(net, jc[i]));
    }
    let mut tape = b.dynamics(&f).unwrap();
    tape.set_layout(
        blocks(&[("m", 1), ("r", 3), ("v", 3), ("q", 4), ("w", 3)]),
        blocks(&[("T", 3)]),
        Vec::new(),
    )
    .unwrap();
    tape
}
