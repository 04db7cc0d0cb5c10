//! The Fig. 7 mission (Açıkmeşe & Ploen 2007: its lander, 4° glide slope) on a 2 s grid, the
//! closed-loop tests' short guidance (`#[macro_use] #[path = "common/fig7_grid.rs"] mod
//! fig7_grid;`, then `concat!(fig7_on_a_2_s_grid!(), r#"…the test's own items…"#)`). A macro
//! so that a test's file stays one `const`.

macro_rules! fig7_on_a_2_s_grid {
    () => {
        r#"
vehicle Lander {
    wet_mass = 1905 kg
    dry_mass = 1505 kg
    thrust_min = 4972 N
    thrust_max = 13260 N
    alpha = 5.086e-4 s/m
}

mission Fig7 {
    frame up = x
    model point_mass(g = [-3.7114, 0, 0] m/s^2, alpha = Lander.alpha)
    input r0 = [1500, 0, 2000] m
    input v0 = [-75, 0, 100] m/s
    initial { r = r0   v = v0   m = Lander.wet_mass }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s   m >= Lander.dry_mass }
    minimize fuel
    subject to {
        norm(T) in Lander.thrust_min .. Lander.thrust_max
        glide_slope(r, 4 deg)
    }
    horizon { step = 2 s   time = search(40 s .. 110 s) }
    convexify lossless
}
"#
    };
}
