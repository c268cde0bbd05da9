"""The fluid's step around a moving embedded body, by the fluid's configured stepper.

The body moves through the step: each stage sees the geometry at its own time (linear in
time between the step's start and end), and the step is taken on the extensive amounts with
the small cut cells' mixing after each stage (:func:`~jaximplode.coupling.embedded.
mix_increment`). The wall pressure, the wall's power and the boundary inflow are the stages'
values weighted as the stepper weights its stage operators, so the work the fluid exchanges
with the wall is the work its update does.
"""

from __future__ import annotations

import jax

from .embedded import (
    as_body,
    cut_state,
    embedded_geometry,
    embedded_rhs,
    mix_increment,
    wall_pressure,
)
from .stages import embedded_stages

__all__ = ["advance_embedded"]


def advance_embedded(
    fluid,
    U,
    t,
    b0,
    b1,
    w,
    dt,
    w_cap=(0.0, 0.0),
    bh=None,
    outer=False,
    phi_mix=0.5,
    wall_model="riemann",
):
    """One step of the fluid around a moving embedded body (no shell), on `fluid` (a
    :class:`~jaximplode.fluid.solver.FluidSolver`, axisymmetric or polar) with the mixing
    threshold `phi_mix`: the fluid's stepper (``fluid.stepper``, in the increment form of
    :func:`~jaximplode.coupling.stages.embedded_stages`) on the extensive amounts with the
    geometry at the stage times (bodies `b0`, `b1` and `bh` at the step's start, end and
    middle, by default the mean of the two). Returns the new cell averages, the
    stage-weighted wall pressure of each column (Pa), the new geometry and ``(boundary
    inflow power, wall power)`` (W), the rates by which the step changes the fluid's total
    energy; with `outer`, also the stage-weighted fluxes through the outer radial face
    ``(n_var, n_z)`` (per second, per radian, outward). `wall_model`: see
    :func:`~jaximplode.coupling.embedded.embedded_rhs`."""
    F, grid = fluid, fluid.grid
    m = F.model
    b0, b1 = as_body(b0), as_body(b1)
    if bh is None:
        bh = jax.tree.map(lambda a, b: 0.5 * (a + b), b0, b1)
    stages = embedded_stages(F.stepper)
    geometry = lambda b: embedded_geometry(grid, b)
    g0, g1 = geometry(b0), geometry(b1)
    geo = {0.0: g0, 1.0: g1}
    if 0.5 in stages.times:
        geo[0.5] = geometry(bh)
    vol0 = grid.volumes() * g0.phi
    e_in, pw_in, f_out, p_rhs = [], [], [], []

    def L(V, g, tt):
        r = embedded_rhs(F, V, tt, g, w, w_cap, outer, wall_model, wall_model == "flux", phi_mix)
        e_in.append(r[1])
        pw_in.append(r[2])
        if outer:
            f_out.append(r[3])
        p_rhs.append(r[-1])
        return r[0]

    def p_wall(V, g):
        qc = cut_state(m.cons_to_prim(V), g)
        return wall_pressure(m, qc, w, qc[m.i_mom] if wall_model == "riemann" else w)

    # the stepper on Q = Q0 + D in increment form (jaximplode.fluid.solver.SSPRK3): stage k
    # evaluates L at U_k = U + D_k on the body at its stage time, and the increment is mixed
    # on the body of the next stage (the step's end after the last)
    at = lambda c: t if c == 0.0 else (t + dt if c == 1.0 else t + c * dt)
    n = len(stages.times)
    Uk, D, inputs = U, None, []
    for k, (a, c) in enumerate(zip(stages.scale, stages.times, strict=True)):
        inputs.append((Uk, geo[c]))
        dL = dt * L(Uk, geo[c], at(c))
        D = dL if k == 0 else a * (D + dL)
        Uk, D = mix_increment(
            grid, geo[stages.times[k + 1] if k + 1 < n else 1.0], U, vol0, D, phi_mix
        )
    Un = Uk
    # the stage operators' effective weights (SSP-RK3: 1/6, 1/6, 2/3)
    pw = p_rhs if wall_model == "flux" else [p_wall(V, g) for V, g in inputs]
    p_bar = stages.weighted(pw)
    power = stages.weighted(pw_in)
    e_bar = stages.weighted(e_in)
    af = grid.angular_factor
    if outer:
        fo = stages.weighted(f_out)
        return Un, p_bar, g1, (af * e_bar, af * power), fo
    return Un, p_bar, g1, (af * e_bar, af * power)
