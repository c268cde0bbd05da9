"""Equations of state: Hugoniot, sound speed, round trips, bad constants."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.cases.fluid_kind import build_material
from jaximplode.eos import IdealGas, LinearPolynomial, MieGruneisen, StiffenedGas
from jaximplode.errors import InputError


def test_mie_gruneisen_principal_hugoniot_is_linear_us_up():
    """Rankine–Hugoniot from (rho0, e=0, p=0): Us = C + S1 up to 1e-6 up to 5 GPa."""
    w = MieGruneisen()
    rho0 = 1000.0
    v0 = 1.0 / rho0
    rho = jnp.linspace(1000.5, 1600.0, 400)
    v = 1.0 / rho
    # p = pi + Gr e with e = p (v0 - v)/2 (energy jump from rest at p0 = 0, e0 = 0).
    pi, gr = w.ref_pressure(rho), w.gruneisen_rho(rho)
    p = pi / (1.0 - 0.5 * gr * (v0 - v))
    up = jnp.sqrt(p * (v0 - v))
    us = v0 * jnp.sqrt(p / (v0 - v))
    sel = p <= 5e9
    assert float(jnp.max(p[sel])) > 4.5e9
    rel = jnp.abs(us - (1490.0 + 1.79 * up)) / us
    assert float(jnp.max(jnp.where(sel, rel, 0.0))) < 1e-6


@pytest.mark.parametrize(
    "eos, rho",
    [
        (MieGruneisen(), 1001.0),
        (MieGruneisen(), 999.0),
        (MieGruneisen(), 1150.0),
        (MieGruneisen(), 950.0),
        (MieGruneisen(S2=0.3, S3=0.1, a=0.2), 1100.0),
        (StiffenedGas(4.4, 6e8), 1000.0),
        (IdealGas(1.4), 1.2),
        (LinearPolynomial.ideal_gas(1.4, 1.3), 1.3),
    ],
)
def test_sound_speed_is_isentropic_derivative(eos, rho):
    """c^2 = dp/drho along the isentrope de = p/rho^2 drho (integrated with RK4)."""
    e0 = 2.0e5 if isinstance(eos, IdealGas | LinearPolynomial) else 1.0e3

    def isentrope_p(drho):
        # Integrate de/drho = p/rho^2 from rho to rho + drho.
        n = 64
        h = drho / n
        r, e = jnp.asarray(rho), jnp.asarray(e0)
        f = lambda r, e: eos.pressure(r, e) / r**2
        for _ in range(n):
            k1 = f(r, e)
            k2 = f(r + h / 2, e + h / 2 * k1)
            k3 = f(r + h / 2, e + h / 2 * k2)
            k4 = f(r + h, e + h * k3)
            e = e + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            r = r + h
        return eos.pressure(r, e)

    d = 1e-4 * rho
    num = (isentrope_p(d) - isentrope_p(-d)) / (2 * d)
    p = eos.pressure(jnp.asarray(rho), jnp.asarray(e0))
    c2 = eos.sound_speed_sq(jnp.asarray(rho), p)
    assert abs(float(num) / float(c2) - 1) < 1e-6


def test_energy_round_trip():
    for eos in (MieGruneisen(), MieGruneisen(S2=0.2, a=0.1), StiffenedGas(4.4, 6e8), IdealGas(1.4)):
        rho = (
            jnp.asarray([900.0, 1000.0, 1200.0])
            if not isinstance(eos, IdealGas)
            else jnp.asarray([0.1, 1.0, 5.0])
        )
        e = jnp.asarray([1e3, 5e4, 2e5])
        p = eos.pressure(rho, e)
        assert np.allclose(eos.internal_energy(rho, p), e, rtol=1e-12)


def test_eos_constants_are_differentiable_leaves():
    g = jax.grad(lambda c: MieGruneisen(C=c).pressure(jnp.asarray(1100.0), jnp.asarray(0.0)))
    c = 1490.0
    fd = (
        MieGruneisen(C=c + 1e-3).pressure(1100.0, 0.0)
        - MieGruneisen(C=c - 1e-3).pressure(1100.0, 0.0)
    ) / 2e-3
    assert abs(float(g(c)) / float(fd) - 1) < 1e-7


@pytest.mark.parametrize(
    "spec, field",
    [
        ({"eos": "ideal-gas", "gamma": 1.0}, "materials.m.gamma"),
        ({"eos": "stiffened-gas", "gamma": 0.9, "p_inf": 1e8}, "materials.m.gamma"),
        ({"eos": "mie-gruneisen", "rho0": 0.0}, "materials.m.rho0"),
        ({"eos": "mie-gruneisen", "C": -5.0}, "materials.m.C"),
        ({"eos": "mie-gruneisen", "Cs": 1.0}, "materials.m.Cs"),
        ({"eos": "unobtainium"}, "materials.m.eos"),
    ],
)
def test_bad_eos_constants_name_the_field(spec, field):
    with pytest.raises(InputError) as e:
        build_material("m", spec)
    assert e.value.field == field
    assert field in str(e.value)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: IdealGas(1.0), "IdealGas.gamma"),
        (lambda: StiffenedGas(0.5, 1e8), "StiffenedGas.gamma"),
        (lambda: MieGruneisen(rho0=-1.0), "MieGruneisen.rho0"),
        (lambda: MieGruneisen(C=0.0), "MieGruneisen.C"),
        (lambda: LinearPolynomial(rho0=0.0), "LinearPolynomial.rho0"),
    ],
)
def test_bad_constants_in_the_python_api(make, field):
    with pytest.raises(InputError) as e:
        make()
    assert e.value.field == field


def test_eos_constants_can_be_batched():
    g = jnp.asarray([1.3, 1.4, 1.67])
    p = jax.vmap(lambda g: IdealGas(g).pressure(jnp.asarray(1.0), jnp.asarray(1.0)))(g)
    np.testing.assert_allclose(p, g - 1.0)
