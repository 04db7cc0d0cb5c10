"""Peer baseline: Açıkmeşe & Ploen (2007) lossless G-FOLD in CVXPY + Clarabel.

Used for the side-by-side timing in docs/performance.md and as an independent numerical check.
Same formulation as descent's lossless path: u = T/m, sigma, z = ln m, trapezoidal dynamics with
the exact position term for piecewise-linear u, Taylor bounds around z0(t), golden-section search
on integer tf (dt fixed). The problem is rebuilt for every tf, as a CVXPY user would write it.

    pip install cvxpy clarabel
    python3 compiler/benches/peers/cvxpy_gfold.py [fig5|fig6|fig7|fig10] [--sign +1|-1]
    python3 compiler/benches/peers/cvxpy_gfold.py --over-n   # canonicalization over N
"""
import sys
import time

import cvxpy as cp
import numpy as np

G_E = 9.807
ALPHA = 1.0 / (225.0 * G_E * np.cos(np.radians(27)))
RHO1 = 6 * 0.3 * 3100 * np.cos(np.radians(27))
RHO2 = 6 * 0.8 * 3100 * np.cos(np.radians(27))
M_WET, M_DRY = 1905.0, 1505.0
G = np.array([-3.7114, 0.0, 0.0])


def build(tf, r0, v0, glide=None, altitude=False, sign=-1.0, dt=1.0):
    """The problem at tf with step dt, and its final log-mass variable."""
    n = int(round(tf / dt))
    r = cp.Variable((3, n + 1))
    v = cp.Variable((3, n + 1))
    z = cp.Variable(n + 1)
    u = cp.Variable((3, n + 1))
    s = cp.Variable(n + 1)
    cons = [r[:, 0] == r0, v[:, 0] == v0, z[0] == np.log(M_WET),
            r[:, n] == 0, v[:, n] == 0, z[n] >= np.log(M_DRY)]
    # Vectorized over nodes, as a careful CVXPY user writes it (keeps canonicalization short).
    cons += [
        v[:, 1:] == v[:, :-1] + dt / 2 * (u[:, :-1] + u[:, 1:]) + np.outer(G * dt, np.ones(n)),
        r[:, 1:] == r[:, :-1] + dt / 2 * (v[:, :-1] + v[:, 1:])
        + sign * dt ** 2 / 12 * (u[:, 1:] - u[:, :-1]),
        z[1:] == z[:-1] - ALPHA * dt / 2 * (s[:-1] + s[1:]),
    ]
    t = np.arange(n + 1) * dt
    z0 = np.log(M_WET - ALPHA * RHO2 * t)
    mu1, mu2 = RHO1 * np.exp(-z0), RHO2 * np.exp(-z0)
    dz = z - z0
    cons += [
        cp.norm(u, axis=0) <= s,
        cp.multiply(mu1, 1 - dz + cp.square(dz) / 2) <= s,
        s <= cp.multiply(mu2, 1 - dz),
        z >= z0,
        z <= np.log(M_WET - ALPHA * RHO1 * t),
    ]
    if glide is not None:
        cons.append(np.tan(np.radians(glide)) * cp.norm(r[1:, :], axis=0) <= r[0, :])
    if altitude:
        cons.append(r[0, :] >= 0)
    return cp.Problem(cp.Maximize(z[n]), cons), z, n


def solve(tf, r0, v0, glide=None, altitude=False, sign=-1.0, dt=1.0):
    prob, z, n = build(tf, r0, v0, glide, altitude, sign, dt)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        return None
    if prob.status not in ("optimal", "optimal_inaccurate"):
        return None
    return M_WET - np.exp(z.value[n])


def golden_integer(f, lo, hi):
    memo = {}

    def F(x):
        if x not in memo:
            val = f(x)
            memo[x] = np.inf if val is None else val
        return memo[x]

    phi = (np.sqrt(5) - 1) / 2
    a, b = lo, hi
    c = int(round(b - phi * (b - a)))
    d = int(round(a + phi * (b - a)))
    while b - a > 2:
        if F(c) == np.inf and F(d) == np.inf:
            # Both probes infeasible: the feasible tf lie between them or beyond; the shipped
            # missions' brackets start feasible-side, so keep the larger half.
            a = c
        elif F(c) <= F(d):
            b = d
        else:
            a = c
        c = int(round(b - phi * (b - a)))
        d = int(round(a + phi * (b - a)))
        if c == d:
            d = c + 1
    best = min(range(a, b + 1), key=F)
    return best, F(best), len(memo)


CASES = {
    "fig5": dict(r0=[1500, 0, 2000], v0=[-75, 0, 100]),
    "fig6": dict(r0=[1500, 0, 2000], v0=[-75, 0, 100], altitude=True),
    "fig7": dict(r0=[1500, 0, 2000], v0=[-75, 0, 100], glide=4),
}

def over_n(repeats=3):
    """Fig. 7 at tf = 78 s with N nodes (dt = 78 s / (N - 1)): CVXPY's problem construction
    and canonicalization (`get_problem_data`), against Clarabel's setup + solve, medians of
    `repeats` runs (compiler/benches/compile.rs measures descent's phases at the same N)."""
    kw = CASES["fig7"]
    r0, v0 = np.array(kw["r0"], float), np.array(kw["v0"], float)
    print("    N  construct  canonicalize  clarabel setup+solve  (ms)  (construct+canon.) / solve")
    for nodes in (50, 200, 500, 1000, 2000):
        dt = 78.0 / (nodes - 1)
        rows = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            prob, _, _ = build(78.0, r0, v0, kw["glide"], False, -1.0, dt)
            t1 = time.perf_counter()
            prob.get_problem_data(cp.CLARABEL)
            t2 = time.perf_counter()
            prob.solve(solver=cp.CLARABEL)
            stats = prob.solver_stats
            solver_s = (stats.setup_time or 0.0) + (stats.solve_time or 0.0)
            rows.append(((t1 - t0) * 1e3, (t2 - t1) * 1e3, solver_s * 1e3))
        construct, canon, solver = (float(np.median([r[i] for r in rows])) for i in range(3))
        print(f"{nodes:5} {construct:10.1f} {canon:13.1f} {solver:21.1f}"
              f"        {100 * (construct + canon) / solver:6.1f} %")


if __name__ == "__main__":
    if "--over-n" in sys.argv:
        over_n()
        sys.exit(0)
    case = sys.argv[1] if len(sys.argv) > 1 else "fig7"
    sign = float(sys.argv[sys.argv.index("--sign") + 1]) if "--sign" in sys.argv else -1.0
    kw = CASES[case]
    # Physical bounds on tf (thesis Eq. 5.41).
    t_min = (M_WET - M_DRY) * np.linalg.norm(kw["v0"]) / RHO2
    t_max = (M_WET - M_DRY) / (ALPHA * RHO1)
    start = time.perf_counter()
    tf, fuel, solves = golden_integer(
        lambda t: solve(t, np.array(kw["r0"], float), np.array(kw["v0"], float),
                        kw.get("glide"), kw.get("altitude", False), sign),
        max(20, int(np.ceil(t_min))), min(150, int(np.floor(t_max))))
    elapsed = time.perf_counter() - start
    print(f"{case}: tf = {tf} s, fuel = {fuel:.2f} kg, {solves} solves, {elapsed:.3f} s total")
