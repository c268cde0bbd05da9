"""Breathing of a submerged elastic cylinder: the coupled frequency against the analytical
fluid-loaded frequency.

The tube (pinned ends) breathes in its first axial mode ``w = W sin(pi z / L)`` in open
water. For that mode the water's pressure is ``P(r) sin(k z)``, ``k = pi / L``, a radial
Helmholtz solution with ``kappa^2 = omega^2/c^2 - k^2``. The soft (E = 1 GPa) tube breathes
below ``c k``, so the field decays away from the tube (``P = K0(q r)``, ``q^2 = -kappa^2``),
the mode does not radiate and its frequency is real. With ``P'(R) = rho omega^2 W`` at the
wall and the shell's ``m_s (omega_0^2 - omega^2) W = -P(R)`` (``m_s = rho_s t``, ``omega_0``
the in-vacuo frequency measured from the same shell without water), the root is the
analytical fluid-loaded frequency, compressibility included. The coupled run's frequency is
measured from the zero crossings of the mid-length radial velocity.

The analytical model is the periodic extension of the mode (neighbouring half-waves in
antiphase), whose pressure vanishes on the planes of the tube's ends. So the coupled set-up
is that problem: the water spans exactly the tube's length, between two pressure-release
planes (reservoir faces at the ambient pressure), with the ends held axially, and the tube
starts from rest displaced in the mode (a velocity kick instead sends most of its energy away
in the impulsive acoustic start). A finite tube in open water is a different problem: it
breathes as a monopole; with its ends held and the same start its frequency came out at
0.885 of this analytical value (measured, not tested). The previous version of this test,
the finite free-ended tube kicked, passed at 1.008 only because the end-cap defect (a
p A / 3 load on each cap, see tests/coupling/test_collapse_coupled.py) drove the tube
axially with 100 times the kick's energy.

Resolution: 2.5 mm cells, 16 across the tube's diameter: 0.9859 of the analytical value
on the code of 2026-12-15 (0.992 when this test was written); at 5 mm cells, 8 across, the
same set-up gave 0.948.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import optimize, special

from jaximplode.cases import implosion_kind as IK
from jaximplode.cases import shell_cases as SC
from jaximplode.coupling.coupled import advance
from jaximplode.shell.dynamics import PressureRamp, init_state
from jaximplode.shell.material import PlasticState

from .helpers import implosion_case

SETS = (
    "material.E=1.0e9",
    "material.yield_stress=1.0e10",
    "material.tangent_modulus=1.0e8",
    "material.elastic=true",
    "imperfections.ovality=0.0",
    "imperfections.eccentricity=0.0",
    "tube.outer_diameter=0.04",
    "tube.thickness=0.001",
    "tube.length=0.2",
    "mesh.n_theta=16",
    "mesh.n_z=17",
    "ends.condition=held",
    "setup.kind=free-field",
    "setup.domain_radius=0.25",
    "setup.domain_half_length=0.35",
    "grid.cell_size=0.0025",
    "grid.refined_length=0.05",
    "grid.ratio=1.06",
    "loading.trigger_overpressure=0.0",
    "solver.dtype=float64",
)


def _frequency(t, v):
    """Angular frequency (rad/s) from the zero crossings of `v(t)` (linear interpolation)."""
    s = np.sign(v)
    i = np.nonzero(s[1:] * s[:-1] < 0)[0]
    tz = t[i] - v[i] * (t[i + 1] - t[i]) / (v[i + 1] - v[i])
    return np.pi / np.mean(np.diff(tz)), len(tz)


def _analytical(omega0, m_s, R, Rc, L, rho=1000.0, c=1490.0):
    k = np.pi / L

    def f(om):
        kap2 = om**2 / c**2 - k**2
        if kap2 > 0:
            q = np.sqrt(kap2)
            Z, Zp, W, Wp = (
                special.j0,
                lambda x: -special.j1(x),
                special.y0,
                lambda x: -special.y1(x),
            )
        else:
            q = np.sqrt(-kap2)
            Z, Zp, W, Wp = special.i0, special.i1, special.k0, lambda x: -special.k1(x)
        # rigid confinement at Rc, or (Rc = None) unbounded water with a decaying field
        B = -Zp(q * Rc) / Wp(q * Rc) if Rc is not None else None
        if B is None:
            assert kap2 < 0, "radiating mode: no real frequency"
            P, dP = W(q * R), q * Wp(q * R)
        else:
            P = Z(q * R) + B * W(q * R)
            dP = q * (Zp(q * R) + B * Wp(q * R))
        # P'(R) = rho om^2 W  and  m_s (omega0^2 - om^2) W = -P(R)
        return m_s * (omega0**2 - om**2) * dP / (rho * om**2) + P

    top = 0.999 * omega0 if Rc is not None else 0.999 * min(omega0, c * k)
    grid = np.linspace(0.02 * omega0, top, 400)
    vals = [f(x) for x in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
        if fa * fb < 0:
            return optimize.brentq(f, a, b)
    raise AssertionError("no root")


def between_release_planes(case, x0, hist0):
    """``(cs, st, sens)``: the coupled set-up of `case` (float64) with the shell starting at
    `x0`, the water exactly over the tube's length (the grid's radial nodes as the case
    makes them, 2.5 mm cells along z), its end planes reservoirs at the ambient pressure."""
    import equinox as eqx

    from jaximplode.cases.implosion import build
    from jaximplode.fluid import boundary as B

    rn, _, za, zb = IK.fluid_nodes(case)
    nodes = (rn, np.linspace(za, zb, int(round((zb - za) / 0.0025)) + 1), za, zb)
    with pytest.MonkeyPatch.context() as mp:
        # the nodes that build_coupled hands to the builder
        mp.setattr(build, "fluid_nodes", lambda c: nodes)
        cs, st, sens = IK.build_coupled(case, "float64", x0, hist0, 1.0e5)
    res = B.Reservoir(p_res=1.0e5)
    cs = eqx.tree_at(lambda c: c.fluid.boundaries, cs, (cs.fluid.boundaries[0], (res, res)))
    return cs, st, sens


@pytest.fixture(scope="module")
def breathing():

    case = implosion_case("experiment", *SETS)
    IK.validate(case)
    model = SC.build_model(case, contact=False)
    hist0 = PlasticState.zeros(model.X.shape[:2] + (4, model.zeta.shape[0]), model.X.dtype)
    R, t, L, Ro = IK.shell_geometry(case)
    # the shell displaced in the first axial breathing mode, 5 um at mid-length
    th = jnp.arctan2(model.X[..., 1], model.X[..., 0])
    e_r = jnp.stack([jnp.cos(th), jnp.sin(th), jnp.zeros_like(th)], axis=-1)
    zz = (model.X[..., 2] - jnp.min(model.X[..., 2])) / L
    x0 = model.X + 5e-6 * jnp.sin(jnp.pi * zz)[..., None] * e_r * model.free
    cs, st, sens = between_release_planes(case, x0, hist0)
    # in vacuo: the same shell, pressure 1e5 outside and inside, same start
    load = PressureRamp(1.0e5, 0.0, 1.0e5)
    s0 = init_state(model, load, x0=x0, dt=1e-7)
    dt_s = float(model.stable_dt(0.8))
    return case, cs, st, sens, model, s0, load, dt_s


def breathing_frequencies(breathing, cs=None, st=None, sens=None, coupled=True):
    """``(w0, w_an, w, n)``: the in-vacuo, analytical fluid-loaded and coupled breathing
    frequencies (rad/s) and the coupled run's number of zero crossings, for the fixture's
    coupled set-up or another one (`cs`, `st`, `sens`, e.g. mode (a)'s); without
    `coupled`, only ``(w0, w_an)``."""
    from jaximplode.shell.dynamics import step as shell_step

    case, cs0, st0, sens0, model, s0, load, dt_s = breathing
    cs = cs0 if cs is None else cs
    st = st0 if st is None else st
    sens = sens0 if sens is None else sens
    e_r = np.asarray(cs0.added_mass.e_r)
    k = model.n_z // 2
    step = jax.jit(lambda s: shell_step(model, s, load, dt_s))
    s, ts, vs = s0, [], []
    for _ in range(1500):
        s = step(s)
        ts.append(float(s.t))
        vs.append(float(np.mean(np.sum(np.asarray(s.v)[:, k] * e_r[:, k], axis=-1))))
    w0, n0 = _frequency(np.array(ts), np.array(vs))
    R, t, L, Ro = IK.shell_geometry(case)
    m_s = float(model.material.rho) * t
    w_an = _analytical(w0, m_s, R, None, L)
    if not coupled:
        return w0, w_an
    dt = float(cs.time_step(st.fluid.U, st.R)[0])
    n_steps = int(2.2 * 2 * np.pi / w_an / dt / 200 + 1) * 200
    hs = []
    for _ in range(n_steps // 200):
        st, h = advance(cs, st, jnp.asarray(1.0), sens, 200)
        hs.append(jax.tree_util.tree_map(np.asarray, h))
    tt = np.concatenate([h["t"] for h in hs])
    vv = np.concatenate([h["v_mid"] for h in hs])
    w, n = _frequency(tt, vv)
    return w0, w_an, w, n


def test_breathing_frequency_matches_the_fluid_loaded_analytical_value(breathing):
    case = breathing[0]
    R, t, L, Ro = IK.shell_geometry(case)
    w0, w_an, w, n = breathing_frequencies(breathing)
    print(
        f"\nbreathing (E = 1 GPa tube, R = {R * 1e3:.2f} mm, L = {L} m, between "
        f"pressure-release planes): in vacuo "
        f"{w0:.0f} rad/s; water: analytical {w_an:.0f} rad/s, coupled {w:.0f} rad/s "
        f"({n} zero crossings), ratio {w / w_an:.4f}; added-mass ratio {(w0 / w_an) ** 2 - 1:.2f}"
    )
    assert abs(w / w_an - 1.0) < 0.05
