"""The elastic confinement (jaximplode/coupling/confinement.py): the Lamé compliance against
the thin-wall hoop formula, and pressure waves in a water-filled tube of the experiment's
confinement (Al 6061-T6, 178 mm bore, 25.4 mm wall) travelling at the Korteweg speed,
against the rigid tube's sound speed."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.cases.fluid_kind import build_material
from jaximplode.cases.implosion_kind import IMPLOSION_DEFAULTS
from jaximplode.coupling.confinement import ElasticConfinement, lame_compliance
from jaximplode.coupling.embedded import wall_pressure
from jaximplode.errors import InputError
from jaximplode.fluid import boundary as B
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.solver import FluidSolver
from jaximplode.grid import Grid

A, H, E, NU, RHO = 0.089, 0.0254, 68.9e9, 0.33, 2700.0


def test_lame_compliance_tends_to_the_thin_wall_hoop_formula():
    for h in (1e-3, 1e-4):
        thin = A * A / (E * h * A)  # xi / p = a^2 / (E h)
        rel = lame_compliance(A, A + h * A, E, NU) / thin - 1.0
        assert abs(rel) < 1.2 * h  # O(h/a): the (1/2 + nu) h/a of the thick-wall terms
    with pytest.raises(InputError):
        ElasticConfinement.tube(A, -0.01, E, NU, RHO)


def _pulse_speeds(t1=1.75e-3):
    """Speeds (m/s) of a pressure pulse launched from the closed end of a water-filled tube
    (10 x 400 cells, 8 m long), rigid and elastic, from its peak's positions at `t1` and
    `2 t1`; the water's density and sound speed, the confinement and its largest bore
    displacement (m). One compiled scan serves both walls and both halves."""
    water = build_material("water", IMPLOSION_DEFAULTS["water"])
    model = FluidModel((water,), ("water",), 2)
    nr, nz, L = 10, 400, 8.0
    grid = Grid((jnp.linspace(0.0, A, nr + 1), jnp.linspace(0.0, L, nz + 1)), "axisymmetric")
    zc = np.asarray(grid.centres(1))
    p0, dp, sig = 3.6e6, 0.3e6, 0.4
    # a pressure bump on the closed end: by symmetry one pulse, running along +z
    p = p0 + dp * np.exp(-0.5 * (zc / sig) ** 2)
    q = jnp.stack(
        [
            jnp.full(grid.shape, 1001.6),
            jnp.zeros(grid.shape),
            jnp.zeros(grid.shape),
            jnp.broadcast_to(jnp.asarray(p), grid.shape),
        ]
    )
    q0 = q[:, 0, -1]
    rho0, c0 = float(model.density(q0)), float(model.sound_speed_prim(q0))
    dt = 0.4 * float(A / nr) / c0
    bcs = ((B.Axis(), B.Wall(velocity=jnp.zeros(nz))), (B.Wall(), B.Wall()))
    solver = FluidSolver(model, grid, bcs, dt_fixed=dt)
    conf = ElasticConfinement.tube(A, H, E, NU, RHO)
    n = int(round(t1 / dt))

    @jax.jit
    def advance(carry, elastic):
        def step(c, _):
            st, xi, v = c
            qq = model.cons_to_prim(st.U)[:, -1, :]
            # the wall's normal into the water is -r
            p_face = wall_pressure(model, qq, -v, -qq[model.i_mom])
            xi1, v1 = conf.advance(xi, v, p_face, p0, dt)
            xi, v = elastic * xi1, elastic * v1  # a rigid wall stays at rest
            s = eqx.tree_at(lambda f: f.boundaries[0][1].velocity, solver, v)
            return (s.step(st, 1.0), xi, v), None

        return jax.lax.scan(step, carry, None, length=n)[0]

    rc = np.asarray(grid.centres(0))
    w_r = rc / rc.sum()  # section-area weights

    def peak(st):
        """The pulse's peak (m): the section-mean pressure's maximum, refined by a parabola
        through its three cells (the elastic tube leaves a slow wake of the wall's
        swelling behind the pulse, which would bias a centroid)."""
        pm = w_r @ (np.asarray(model.cons_to_prim(st.U)[model.i_E]) - p0)
        j = int(np.argmax(pm))
        a, b, c = pm[j - 1], pm[j], pm[j + 1]
        return float(zc[j] + 0.5 * (a - c) / (a - 2.0 * b + c) * (zc[1] - zc[0]))

    out = []
    for elastic in (0.0, 1.0):
        carry = (solver.init(model.prim_to_cons(q)), jnp.zeros(nz), jnp.zeros(nz))
        carry = advance(carry, elastic)
        z1, s1 = peak(carry[0]), float(carry[0].t)
        carry = advance(carry, elastic)
        z2, s2 = peak(carry[0]), float(carry[0].t)
        assert int(carry[0].result) == 0
        out.append(((z2 - z1) / (s2 - s1), float(jnp.max(jnp.abs(carry[1])))))
    return out[0][0], out[1][0], rho0, c0, conf, out[1][1]


@pytest.mark.slow  # 20 s; slow to keep CI in time
def test_pressure_waves_in_the_elastic_confinement_run_at_the_korteweg_speed():
    c_rigid, c_el, rho, c, conf, xi_max = _pulse_speeds()
    c_k = float(conf.korteweg_speed(rho, c, A))
    print(
        f"\npulse speed: rigid tube {c_rigid:.1f} m/s (water c = {c:.1f}), elastic "
        f"{c_el:.1f} m/s against Korteweg-Lame {c_k:.1f} ({c_el / c_k:.4f}); "
        f"max bore displacement {xi_max * 1e6:.2f} um"
    )
    assert abs(c_rigid / c - 1.0) < 0.01
    assert abs(c_el / c_k - 1.0) < 0.015
    assert c_k < 0.9 * c  # the effect is not small: 12 % for this tube
