"""Peer baseline for an emitted solver's re-solve: Açıkmeşe & Ploen (2007) Fig. 7 at a fixed
tf = 78 s (79 nodes, dt = 1 s) in CVXPY + Clarabel, written once with the initial position and
velocity as `cp.Parameter`s (DPP), then re-solved at new values: what a CVXPY user does to
re-solve one problem at new inputs (CVXPY caches the parameters' map to the solver's data;
Clarabel is set up anew by every `solve`). The formulation is cvxpy_gfold.py's (the same
lossless convexification as descent's; see there).

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install cvxpy clarabel
    /tmp/venv/bin/python3 compiler/benches/peers/cvxpy_resolve.py [repeats] [--driver-settings]

`--driver-settings` runs Clarabel with the settings descent's lossless driver uses
(runtime::lossless::drive::DriveSettings: iterative refinement off, presolve off; every other
setting Clarabel's default, as there), so that the two re-solves differ only in the
formulation and in what surrounds Clarabel.

Prints the first solve (with DPP compilation) and the median [min, max] of the re-solves: the
wall time of `Problem.solve` (CVXPY applying the parameters, Clarabel's setup and solve,
unpacking the solution), and the solve time Clarabel reports (`solver_stats.solve_time`, its
own clock: not a part of the wall time to subtract). The inputs drawn
alternately at the file's values and at a nearby point (the downrange position × 1.01), as
the quickstart's emitted crate's `benches/resolve.rs` (`descent emit --bench`) does (the
quickstart is Fig. 7 with z up: its `r0[0]` is this `r0[2]`).
"""
import sys
import time

import cvxpy as cp
import numpy as np

from cvxpy_gfold import ALPHA, G, M_DRY, M_WET, RHO1, RHO2

R0 = np.array([1500.0, 0.0, 2000.0])
V0 = np.array([-75.0, 0.0, 100.0])


def build(tf=78.0, dt=1.0, glide=4.0, sign=-1.0):
    """Fig. 7 at `tf` with `r0`, `v0` as parameters (DPP: they enter affinely)."""
    n = int(round(tf / dt))
    r0, v0 = cp.Parameter(3), cp.Parameter(3)
    r = cp.Variable((3, n + 1))
    v = cp.Variable((3, n + 1))
    z = cp.Variable(n + 1)
    u = cp.Variable((3, n + 1))
    s = cp.Variable(n + 1)
    cons = [r[:, 0] == r0, v[:, 0] == v0, z[0] == np.log(M_WET),
            r[:, n] == 0, v[:, n] == 0, z[n] >= np.log(M_DRY)]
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
        np.tan(np.radians(glide)) * cp.norm(r[1:, :], axis=0) <= r[0, :],
    ]
    prob = cp.Problem(cp.Maximize(z[n]), cons)
    assert prob.is_dpp()
    return prob, r0, v0, z, n


# What descent's driver changes from Clarabel's defaults (runtime::lossless::drive).
DRIVER_SETTINGS = {"iterative_refinement_enable": False, "presolve_enable": False}


def timed(prob, settings):
    t0 = time.perf_counter()
    prob.solve(solver=cp.CLARABEL, **settings)
    wall = time.perf_counter() - t0
    return wall, prob.solver_stats.solve_time or 0.0


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    settings = DRIVER_SETTINGS if "--driver-settings" in sys.argv[1:] else {}
    repeats = int(args[0]) if args else 30
    print(f"Clarabel settings: {settings or 'defaults'}")
    prob, r0, v0, z, n = build()
    r0.value, v0.value = R0, V0
    wall, clarabel = timed(prob, settings)
    fuel = M_WET - np.exp(z.value[n])
    print(f"first solve (DPP compilation + Clarabel): {wall * 1e3:.1f} ms, "
          f"Clarabel {clarabel * 1e3:.1f} ms, fuel {fuel:.3f} kg ({prob.status})")
    walls, solves, statuses, iterations = [], [], {}, []
    for k in range(repeats):
        near = k % 2 == 0
        r0.value = R0 * np.array([1.0, 1.0, 1.01]) if near else R0
        v0.value = V0
        wall, clarabel = timed(prob, settings)
        walls.append(wall)
        solves.append(clarabel)
        statuses[prob.status] = statuses.get(prob.status, 0) + 1
        iterations.append(prob.solver_stats.num_iters)
    walls, solves = np.array(walls) * 1e3, np.array(solves) * 1e3

    def row(name, x):
        print(f"{name}: median {np.median(x):.2f} ms [{x.min():.2f}, {x.max():.2f}]")

    print(f"{repeats} re-solves, alternately at the file's r0, v0 and near them ({statuses}):")
    row("  Problem.solve (wall)", walls)
    row("  Clarabel's reported solve time", solves)
    print(f"  Clarabel iterations: {min(iterations)}-{max(iterations)}")


if __name__ == "__main__":
    main()
