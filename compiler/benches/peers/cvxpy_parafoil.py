"""Peer baseline: the kinematic Titan parafoil (missions/parafoil_kinematic.descent, after
Leeman, Preda, Huertas & Bennani 2021) by successive convexification in CVXPY + Clarabel.

Used for the side-by-side timing in docs/performance.md (issue 12 item 5) and as an
independent check of descent's objective. Same problem as the missions `Banded` and `OnPolar`:
N = 31 nodes over the closed-form glide time, states x (east, north) and u (horizontal air
velocity), control a = u' held first-order (piecewise linear), so the discrete dynamics are
exact: u+ = u + dt (a + a+) / 2, x+ = x + dt u + dt^2 (a / 3 + a+ / 6) + dt W (the wind table
is constant below 200 m). Objective: ||x_N|| + 20 s ||u_N - V_s into_wind|| + 1 s int ||a|| dt
(trapezoid on the nodes). `Banded`: (1 - 5 %) V(t) <= ||u|| <= V(t), the lower bound linearized
about the reference's direction (a restriction); `OnPolar`: ||u|| = V(t) linearized, with an
l1-penalized buffer; both ||a|| <= turn_rate_max * (lower edge) V(t).

The same SCvx scheme as descent's, as far as CVXPY expresses it: variables scaled by their
block's largest magnitude on the guess, the objective divided by its value on the guess,
buffers of the linearized rows at w_nu = 1e4, the quadratic soft trust region
w_D = 1e-4 * trust_region on the scaled step, every step taken (descent takes every step of
these two missions at the base trust weight: `descent solve ... --verbose`), stopped when the
buffers are below 1e-4 and the step below 1e-4 or the objective changed by at most 1e-5 of
itself. The problem is built once with parameters (DPP), so CVXPY canonicalizes once and
each iteration only re-solves, as a careful CVXPY user would write it.

    pip install cvxpy clarabel
    python3 compiler/benches/peers/cvxpy_parafoil.py [Banded|OnPolar] [--runs 10]
"""
import sys
import time

import cvxpy as cp
import numpy as np

# missions/lib/titan.descent
G_TITAN = 1.352
RHO0 = 5.43
H_SCALE = 1953.125
MASS, AREA = 201.4, 7.25
CL = 0.091 + 0.90 * (0.35 / 0.72)
CD = 1.3 * (0.25 + 0.12 * (0.35 / 0.72) ** 2) + 0.4 * 0.25 / AREA
GAMMA = np.arctan2(CD, CL)
V_TRIM = np.sqrt(2 * MASS * G_TITAN / (RHO0 * AREA * np.hypot(CL, CD)))
V_S, V_Z = V_TRIM * np.cos(GAMMA), V_TRIM * np.sin(GAMMA)
WIND = np.array([0.3, 1.0])
INTO_WIND = -WIND / np.linalg.norm(WIND)

# missions/parafoil_kinematic.descent
H0 = 183.0
X0 = np.array([9.0, -7.0])
BAND = 0.05
TURN_RATE_MAX = np.radians(12.0)
N = 31
W_NU = 1e4
TRUST = {"Banded": 1.0, "OnPolar": 3.0}
TOL, FLAT = 1e-4, 1e-5


def glide_speed(h):
    return V_S * np.exp(h / (2 * H_SCALE))


def glide_altitude(t):
    return -2 * H_SCALE * np.log(np.exp(-H0 / (2 * H_SCALE)) + V_Z * t / (2 * H_SCALE))


def glide_time():
    return 2 * H_SCALE * (1 - np.exp(-H0 / (2 * H_SCALE))) / V_Z


def guess(tf):
    tau = np.linspace(0, 1, N)
    v0 = glide_speed(H0)
    w = 6.2832
    x = X0[:, None] + tf / w * v0 * np.array([np.sin(w * tau), 1 - np.cos(w * tau)]) \
        + np.outer(WIND, tau * tf)
    u = v0 * np.array([np.cos(w * tau), np.sin(w * tau)])
    a = w / tf * v0 * np.array([-np.sin(w * tau), np.cos(w * tau)])
    return x, u, a


def objective(x, u, a, dt, lib):
    trap = np.full(N, dt)
    trap[[0, -1]] = dt / 2
    norm = (lambda v: cp.norm(v, axis=0)) if lib is cp else (lambda v: np.linalg.norm(v, axis=0))
    return norm(x[:, -1:])[0] + 20 * norm(u[:, -1:] - (V_S * INTO_WIND)[:, None])[0] \
        + trap @ norm(a)


def build(mission, tf, scales, j0):
    dt = tf / (N - 1)
    sx, su, sa = scales
    xh, uh, ah = cp.Variable((2, N)), cp.Variable((2, N)), cp.Variable((2, N))
    x, u, a = sx * xh, su * uh, sa * ah
    ref = [cp.Parameter((2, N)) for _ in range(3)]
    direction = cp.Parameter((2, N))  # u_ref / ||u_ref||
    speed = glide_speed(glide_altitude(np.linspace(0, tf, N)))
    cons = [
        x[:, 0] == X0, u[:, 0] == glide_speed(H0) * np.array([1.0, 0.0]),
        u[:, 1:] == u[:, :-1] + dt / 2 * (a[:, :-1] + a[:, 1:]),
        x[:, 1:] == x[:, :-1] + dt * u[:, :-1] + dt ** 2 * (a[:, :-1] / 3 + a[:, 1:] / 6)
        + np.outer(WIND * dt, np.ones(N - 1)),
    ]
    along = cp.sum(cp.multiply(direction, u), axis=0)  # the linearization of ||u||
    buffer = cp.Variable(N, nonneg=True)
    if mission == "Banded":
        cons += [cp.norm(u, axis=0) <= speed,
                 cp.norm(a, axis=0) <= TURN_RATE_MAX * (1 - BAND) * speed,
                 ((1 - BAND) * speed - along) / su <= buffer]
    else:
        cons += [cp.norm(a, axis=0) <= TURN_RATE_MAX * speed,
                 cp.abs(along - speed) / su <= buffer]
    step = cp.sum_squares(xh - ref[0]) + cp.sum_squares(uh - ref[1]) + cp.sum_squares(ah - ref[2])
    cost = objective(x, u, a, dt, cp) / j0 + W_NU * cp.sum(buffer) \
        + 1e-4 * TRUST[mission] * step
    return cp.Problem(cp.Minimize(cost), cons), (xh, uh, ah), ref, direction, buffer


def solve(mission):
    t_start = time.perf_counter()
    tf = glide_time()
    dt = tf / (N - 1)
    x, u, a = guess(tf)
    scales = [np.abs(v).max() for v in (x, u, a)]
    j0 = objective(x, u, a, dt, np)
    prob, (xh, uh, ah), ref, direction, buffer = build(mission, tf, scales, j0)
    solver_s, ipm, j_prev = 0.0, 0, j0
    for it in range(1, 101):
        for p, v, s in zip(ref, (x, u, a), scales):
            p.value = v / s
        direction.value = u / np.linalg.norm(u, axis=0)
        prob.solve(solver=cp.CLARABEL)
        solver_s += prob.solver_stats.solve_time
        ipm += prob.solver_stats.num_iters
        new = [v.value * s for v, s in zip((xh, uh, ah), scales)]
        step = max(np.linalg.norm(np.vstack([(n - o)[:, k] / s for n, o, s in
                                             zip(new, (x, u, a), scales)]))
                   for k in range(N))
        x, u, a = new
        j = objective(x, u, a, dt, np)
        flat = abs(j - j_prev) <= FLAT * abs(j_prev)
        j_prev = j
        if buffer.value.sum() <= TOL and (step <= TOL or flat):
            break
    total = time.perf_counter() - t_start
    polar = glide_speed(glide_altitude(np.linspace(0, tf, N)))
    err = np.abs(np.linalg.norm(u, axis=0) - polar).max() / polar.max()
    return j, it, ipm, solver_s, total, err


def main():
    mission = next((a for a in sys.argv[1:] if not a.startswith("--") and not a.isdigit()),
                   "OnPolar")
    runs = int(sys.argv[sys.argv.index("--runs") + 1]) if "--runs" in sys.argv else 1
    rows = [solve(mission) for _ in range(runs)]
    j, it, ipm, _, _, err = rows[0]
    solver_ms = sorted(r[3] * 1e3 for r in rows)
    total_ms = sorted(r[4] * 1e3 for r in rows)
    print(f"{mission}: objective {j:.6f}, {it} SCvx iterations, {ipm} interior-point "
          f"iterations, max | ||u|| - V | / V_max = {err:.2e}")
    print(f"  Clarabel solve time (sum over iterations) min {solver_ms[0]:.1f} / median "
          f"{solver_ms[len(rows) // 2]:.1f} ms; whole (build + canonicalize + SCvx) min "
          f"{total_ms[0]:.1f} / median {total_ms[len(rows) // 2]:.1f} ms over {runs} runs")


if __name__ == "__main__":
    main()
