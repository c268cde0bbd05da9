"""Mode (a)'s lobe added mass, from the fluid alone: a wall ``R0 + a(t) cos(nθ)`` in water on
the 3D polar grid (``tests/coupling/test_embedded_polar.py``'s set-up), with the wall pressure's
mode-n part fitted to ``ä`` and ``ȧ``. It reports three added masses against the exact
outgoing-wave value ``-(rho R / kR) Re[H_n(kR) / H_n'(kR)]``:

- the wall-Riemann pressure ``p* = p + rho c (w - u)`` of the cut cells, which is what the
  fluid's wall flux uses and what loads the shell;
- the cut cells' own pressure ``p``;
- the in-phase and quadrature parts of the cut cells' radial velocity against the wall's.

Their quadrature part times ``rho c`` is the difference between the first two.

    python benchmarks/lobe_added_mass.py [--n 2] [--cells 20] [--sectors 48] [--kR 0.1]
        [--riemann hllc|thornber|acoustic] [--wall riemann|cell|flux] [--amplitude 1e-4]

The defaults are mode (a)'s scheme (``--riemann acoustic --wall flux``); ``--riemann hllc
--wall riemann`` is mode (b)'s, which mode (a) used before. The switches locate the error
(README section "Mode (a)"):

- ``--riemann thornber``: HLLC on face states whose normal-velocity jump is scaled by
  ``z = min(1, M)``, M the larger local Mach number (Thornber, Mosedale, Drikakis, Youngs &
  Williams, J. Comput. Phys. 227, 2008, eq. 11), which removes the ``rho c du/2`` pressure
  dissipation of a low-Mach flow; in water every flow is low-Mach, shocks included, so it
  also halves the dissipation of acoustic fronts (the impulsive ``rho c w`` start gives
  0.96 of theory, against the 2 % target);
- ``--riemann acoustic``: :class:`~jaximplode.fluid.riemann.JumpScaledHLLC`, the same
  scaling with ``z = min(1, |dp| / (rho c |du_n|))``: an acoustic simple wave or shock has
  ``|dp| = rho c |du_n|`` and keeps plain HLLC, an incompressible near field has
  ``|dp| << rho c |du_n|``;
- ``--wall cell``: the moving wall takes the cut cell's own pressure, not the wall-Riemann
  ``p + rho c (w - u)``; ``--wall flux``: ``u`` is the cut cell's volume outflow per unit
  wall area and the θ step walls slip (mode (a)'s scheme with ``--riemann acoustic``).

``--cells`` counts the uniform radial cells over 0-40 mm (R0 = 20.5 mm). One JSON line goes
to stdout and to ``benchmarks/results/lobe_added_mass_<settings>.json``. Float64; about
35 s at 16 cells and 16 sectors, and 200 s at 20 and 48 (2-core CPU).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from scipy import optimize, special  # noqa: E402

from jaximplode.coupling import embedded_geometry, mix  # noqa: E402
from jaximplode.coupling.coupled import advance_embedded  # noqa: E402
from jaximplode.coupling.embedded import cut_state  # noqa: E402
from jaximplode.eos import MieGruneisen  # noqa: E402
from jaximplode.fluid import boundary as B  # noqa: E402
from jaximplode.fluid.model import FluidModel  # noqa: E402
from jaximplode.fluid.riemann import HLLC, JumpScaledHLLC  # noqa: E402
from jaximplode.fluid.solver import FluidSolver  # noqa: E402
from jaximplode.grid import Grid, progressive_nodes, uniform_nodes  # noqa: E402

RHO, C, R_MEAN, P0 = 1000.0, 1490.0, 0.0205, 1.0e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2)
    ap.add_argument("--cells", type=int, default=20)
    ap.add_argument("--sectors", type=int, default=48)
    ap.add_argument("--kR", type=float, default=0.1)
    ap.add_argument("--periods", type=float, default=2.0)
    ap.add_argument("--amplitude", type=float, default=1e-4, help="lobe amplitude (m)")
    ap.add_argument("--radius", type=float, default=R_MEAN, help="mean wall radius (m)")
    ap.add_argument("--riemann", choices=("hllc", "thornber", "acoustic"), default="acoustic")
    ap.add_argument("--wall", choices=("riemann", "cell", "flux"), default="flux")
    a = ap.parse_args()
    R0 = a.radius
    h0, r_out, n_out = 0.04 / a.cells, 0.4, 30
    ratio = optimize.brentq(lambda q: h0 * (q**n_out - 1) / (q - 1) - (r_out - 0.04), 1.0001, 2)
    r_nodes = progressive_nodes([0.0, 0.04, r_out], [a.cells, n_out], [1.0, ratio])
    grid = Grid(
        (r_nodes, uniform_nodes(0.0, 2 * np.pi, a.sectors), uniform_nodes(0.0, 0.2, 2)), "polar"
    )
    water = MieGruneisen(rho0=RHO, C=C, S1=1.79, S2=0.0, S3=0.0, gamma0=0.11, a=0.0)
    bcs = (
        (B.Axis(), B.Characteristic(P0)),
        (B.Periodic(), B.Periodic()),
        (B.Wall(), B.Wall()),
    )
    riemann = {
        "hllc": HLLC(),
        "thornber": JumpScaledHLLC("mach"),
        "acoustic": JumpScaledHLLC("acoustic"),
    }[a.riemann]
    fl = FluidSolver(FluidModel((water,), ("water",), 3), grid, bcs, cfl=0.5, riemann=riemann)

    th = np.asarray(grid.centres(1))
    shape = jnp.asarray(np.cos(a.n * th)[:, None] * np.ones((1, 2)))
    om = a.kR * C / R0
    amp = a.amplitude
    Rt = lambda t: R0 + amp * (1 - jnp.cos(om * t)) * shape
    z = jnp.zeros(grid.shape)
    U = fl.model.prim_to_cons(jnp.stack([z + RHO, z, z, z, z + P0]))
    geo0 = embedded_geometry(grid, Rt(0.0))
    U = mix(grid, geo0, U * (grid.volumes() * geo0.phi)[None])[0]
    rate = jnp.where(geo0.phi > 0, fl.signal_rates(U), 0.0)
    dt = 0.5 / float(jnp.max(rate))

    @jax.jit
    def step(U, t):
        b0, b1 = Rt(t), Rt(t + dt)
        Un, p_bar, _, _ = advance_embedded(fl, U, t, b0, b1, (b1 - b0) / dt, dt, wall_model=a.wall)
        qc = cut_state(fl.model.cons_to_prim(U), embedded_geometry(grid, b0))
        return Un, p_bar, qc[4], qc[1]

    proj = np.asarray(shape) / np.sum(np.asarray(shape) ** 2)
    T = 2 * np.pi / om
    n_steps = int(a.periods * T / dt)
    rows = []
    t0 = time.perf_counter()
    for i in range(n_steps):
        U, p_star, p_c, u_c = step(U, i * dt)
        rows.append([float(jnp.sum(v * proj)) for v in (p_star, p_c, u_c)])
    wall = time.perf_counter() - t0
    rows = np.asarray(rows)
    ts = (np.arange(n_steps) + 0.5) * dt
    win = ts > 0.25 * T
    acc = amp * om**2 * np.cos(om * ts[win])
    vel = amp * om * np.sin(om * ts[win])
    X = np.stack([acc, vel, np.ones_like(acc)], axis=1)
    hr = special.hankel1(a.n, a.kR) / special.h1vp(a.n, a.kR)
    m_exact = -(RHO * R0 / a.kR) * hr.real
    fit = lambda y: np.linalg.lstsq(X, y[win], rcond=None)[0]
    c_star, c_c = fit(rows[:, 0]), fit(rows[:, 1])
    u_fit = np.linalg.lstsq(np.stack([vel, acc, np.ones_like(acc)], 1), rows[win, 2], rcond=None)[0]
    out = {
        "n": a.n,
        "kR": a.kR,
        "cells_across_R": R0 / h0,
        "radius_m": R0,
        "sectors": a.sectors,
        "amplitude_m": amp,
        "riemann": a.riemann,
        "wall": a.wall,
        "steps": n_steps,
        "dt_s": dt,
        "wall_s": wall,
        "m_exact_kg_m2": m_exact,
        "m_potential_flow_kg_m2": RHO * R0 / a.n if a.n > 0 else None,  # 2D breathing: none
        "added_mass_wall_riemann_ratio": c_star[0] / m_exact,
        "added_mass_cut_cell_pressure_ratio": c_c[0] / m_exact,
        "u_cut_over_w_in_phase": u_fit[0],
        "u_cut_over_w_quadrature": u_fit[1] * om,
        "rho_c_quadrature_kg_m2": -RHO * C * u_fit[1],
        "damping_wall_riemann_Pa_s_m": c_star[1],
        "damping_cut_cell_pressure_Pa_s_m": c_c[1],
    }
    line = json.dumps(out)
    print(line)
    res = pathlib.Path(__file__).resolve().parent / "results"
    res.mkdir(exist_ok=True)
    tag = f"n{a.n}_{a.cells}c{a.sectors}s_kR{a.kR:g}_{a.riemann}_{a.wall}_a{amp:g}_R{R0:g}"
    name = f"lobe_added_mass_{tag}.json"
    (res / name).write_text(line + "\n")


if __name__ == "__main__":
    main()
