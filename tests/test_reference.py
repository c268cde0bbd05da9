"""Self-checks of the independent reference solutions in ``tests/reference``.

Measured reference numbers (recorded here for the solver tests):

* water-air shock tube (water: gamma=4.4, p_inf=6e8 Pa, rho=1000 kg/m^3, p=1e9 Pa;
  air: gamma=1.4, rho=50 kg/m^3, p=1e5 Pa; both at rest):
  p* = 1.4190477e7 Pa, u* = 482.6104 m/s (rarefaction into water, shock into air at
  583.93 m/s, rho*_water = 804.445 kg/m^3, rho*_air = 288.168 kg/m^3).
* Keller-Miksis, R0 = 1 mm, p_g0 = 1 kPa, p_inf = 0.1 MPa, rho = 1000 kg/m^3,
  c = 1450 m/s, kappa = 1.4: t_min = 93.02 us (Rayleigh time 91.93 us), R_min = 59.5 um.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.reference.exact_riemann import SGState, sample, solution, star_state, wave_speeds
from tests.reference.keller_miksis import RAYLEIGH_FACTOR, keller_miksis, rayleigh_collapse_time

# ---------------------------------------------------------------------------------------
# Exact Riemann solver
# ---------------------------------------------------------------------------------------

WATER = SGState(rho=1000.0, u=0.0, p=1e9, gamma=4.4, p_inf=6e8)
AIR = SGState(rho=50.0, u=0.0, p=1e5, gamma=1.4)

# Toro (2009), table 4.1 data and table 4.2 exact star values (gamma = 1.4).
TORO_TESTS = [
    # (rhoL, uL, pL), (rhoR, uR, pR), p_star, u_star
    ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.30313, 0.92745),
    ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.00189, 0.0),
    ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 460.894, 19.5975),
    ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 46.0950, -6.19633),
    ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 1691.64, 8.68975),
]


def _energy_density(rho, u, p, s: SGState):
    """Total energy per unit volume [J/m^3] of a stiffened gas."""
    return (p + s.gamma * s.p_inf) / (s.gamma - 1.0) + 0.5 * rho * u**2


@pytest.mark.parametrize("data", TORO_TESTS, ids=[f"toro{i + 1}" for i in range(5)])
def test_toro_star_states(data):
    (l, r, p_ref, u_ref) = data
    p, u = star_state(SGState(*l, gamma=1.4), SGState(*r, gamma=1.4))
    # Table values are rounded to 5-6 significant digits (test 2 to 3).
    assert p == pytest.approx(p_ref, rel=1e-5, abs=5e-6)
    assert u == pytest.approx(u_ref, rel=1e-5, abs=5e-6)


def test_sod_profile_regions():
    left, right = SGState(1.0, 0.0, 1.0, 1.4), SGState(0.125, 0.0, 0.1, 1.4)
    sol = solution(left, right, np.array([0.0, 0.45, 0.6, 0.8, 1.0]), x0=0.5, t=0.25)
    np.testing.assert_allclose(sol["rho"][[0, -1]], [1.0, 0.125])
    assert sol["rho"][2] == pytest.approx(0.42632, abs=5e-6)  # left star (Toro table 4.2)
    assert sol["rho"][3] == pytest.approx(0.26557, abs=5e-6)  # right star
    # x = 0.45 lies inside the rarefaction fan: isentropic and on the u - c = xi family.
    rho, u, p = sol["rho"][1], sol["u"][1], sol["p"][1]
    assert p / rho**1.4 == pytest.approx(1.0, rel=1e-12)
    assert u - math.sqrt(1.4 * p / rho) == pytest.approx((0.45 - 0.5) / 0.25, rel=1e-12)
    np.testing.assert_array_equal(sol["material"], [0, 0, 0, 1, 1])


def test_trivial_and_mirror_symmetry():
    s = SGState(2.0, 3.0, 5.0, 1.6, 1.0)
    p, u = star_state(s, s)
    assert p == pytest.approx(5.0, rel=1e-12) and u == pytest.approx(3.0, rel=1e-12)
    # Mirroring x -> -x swaps the states and flips velocities.
    p1, u1 = star_state(WATER, AIR)
    mirrored_air = SGState(AIR.rho, -AIR.u, AIR.p, AIR.gamma, AIR.p_inf)
    mirrored_water = SGState(WATER.rho, -WATER.u, WATER.p, WATER.gamma, WATER.p_inf)
    p2, u2 = star_state(mirrored_air, mirrored_water)
    assert p2 == pytest.approx(p1, rel=1e-12) and u2 == pytest.approx(-u1, rel=1e-12)


def test_vacuum_raises():
    with pytest.raises(ValueError, match="vacuum"):
        star_state(SGState(1.0, -10.0, 0.4, 1.4), SGState(1.0, 10.0, 0.4, 1.4))


def test_water_air_star_state():
    """Water-air shock tube: p* = 1.4190477e7 Pa, u* = 482.6104 m/s."""
    p, u = star_state(WATER, AIR)
    assert p == pytest.approx(1.4190477e7, rel=1e-7)
    assert u == pytest.approx(482.6104, rel=1e-6)
    ws = wave_speeds(WATER, AIR)
    assert ws["left_kind"] == "rarefaction" and ws["right_kind"] == "shock"


def test_water_air_rankine_hugoniot():
    """Jump conditions across the air shock, using only sampled states."""
    ws = wave_speeds(WATER, AIR)
    s_shock = ws["right_head"]
    pre = sample(WATER, AIR, np.array([s_shock * (1 + 1e-9) + 1.0]))
    post = sample(WATER, AIR, np.array([0.5 * (ws["contact"] + s_shock)]))
    r1, u1, p1 = (pre[k][0] for k in ("rho", "u", "p"))
    r2, u2, p2 = (post[k][0] for k in ("rho", "u", "p"))
    assert pre["material"][0] == post["material"][0] == 1
    # Shock speed from mass conservation alone, then check it against the sampled jump.
    s = (r2 * u2 - r1 * u1) / (r2 - r1)
    assert s == pytest.approx(s_shock, rel=1e-9)
    w1, w2 = u1 - s, u2 - s
    e1 = _energy_density(r1, w1, p1, AIR)
    e2 = _energy_density(r2, w2, p2, AIR)
    mass = (r1 * w1, r2 * w2)
    mom = (r1 * w1**2 + p1, r2 * w2**2 + p2)
    energy = ((e1 + p1) * w1, (e2 + p2) * w2)
    for a, b in (mass, mom, energy):
        assert a == pytest.approx(b, rel=1e-9)


def test_water_air_rarefaction_isentropic():
    ws = wave_speeds(WATER, AIR)
    head, tail = ws["left_head"], ws["left_tail"]
    xi = np.linspace(head, tail, 201)[1:-1]
    fan = sample(WATER, AIR, xi)
    g, pinf = WATER.gamma, WATER.p_inf
    entropy = (fan["p"] + pinf) / fan["rho"] ** g
    np.testing.assert_allclose(entropy, (WATER.p + pinf) / WATER.rho**g, rtol=1e-10)
    c = np.sqrt(g * (fan["p"] + pinf) / fan["rho"])
    # Left-facing fan: J+ = u + 2c/(gamma-1) constant, and the fan is a u - c = xi family.
    j_plus = fan["u"] + 2.0 * c / (g - 1.0)
    np.testing.assert_allclose(j_plus, WATER.u + 2.0 * WATER.sound_speed / (g - 1.0), rtol=1e-12)
    np.testing.assert_allclose(fan["u"] - c, xi, rtol=1e-10, atol=1e-9)
    assert np.all(np.diff(fan["p"]) < 0.0) and np.all(fan["material"] == 0)
    # The fan tail connects continuously to the star state.
    tail_state = sample(WATER, AIR, np.array([tail]))
    assert tail_state["p"][0] == pytest.approx(ws["p_star"], rel=1e-12)
    assert tail_state["rho"][0] == pytest.approx(ws["rho_star_left"], rel=1e-12)


def _mass(left, right, x_a, x_b, x0, t):
    """Integral of rho over [x_a, x_b], split at the wave edges (Gauss-Legendre per piece)."""
    ws = wave_speeds(left, right)
    edges = [ws[k] for k in ("left_head", "left_tail", "contact", "right_tail", "right_head")]
    pts = np.unique(np.clip([x_a, *(x0 + e * t for e in edges), x_b], x_a, x_b))
    nodes, weights = np.polynomial.legendre.leggauss(40)
    total = 0.0
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        x = 0.5 * (a + b) + 0.5 * (b - a) * nodes
        total += 0.5 * (b - a) * np.dot(weights, solution(left, right, x, x0, t)["rho"])
    return total


@pytest.mark.parametrize(
    "left, right, half_width, t",
    [
        (SGState(1.0, 0.0, 1.0, 1.4), SGState(0.125, 0.0, 0.1, 1.4), 0.5, 0.25),
        (SGState(1.0, 0.0, 1000.0, 1.4), SGState(1.0, 0.0, 0.01, 1.4), 0.5, 0.012),
        (SGState(1.0, -2.0, 0.4, 1.4), SGState(1.0, 2.0, 0.4, 1.4), 0.5, 0.15),
        (WATER, AIR, 1.0, 1e-4),
    ],
    ids=["sod", "toro3", "toro2", "water-air"],
)
def test_mass_conservation(left, right, half_width, t):
    x0 = 0.0
    x_a, x_b = x0 - half_width, x0 + half_width
    ws = wave_speeds(left, right)
    assert x_a < x0 + ws["left_head"] * t and x0 + ws["right_head"] * t < x_b
    m0 = half_width * (left.rho + right.rho)
    inflow = (left.rho * left.u - right.rho * right.u) * t  # boundary fluxes (constant states)
    assert _mass(left, right, x_a, x_b, x0, t) == pytest.approx(m0 + inflow, rel=1e-6)
    # Also with a plain fine midpoint rule, independent of the wave positions.
    n = 400_000
    x = x_a + (np.arange(n) + 0.5) * (2 * half_width / n)
    mid = solution(left, right, x, x0, t)["rho"].sum() * (2 * half_width / n)
    assert mid == pytest.approx(m0 + inflow, rel=1e-4)


# ---------------------------------------------------------------------------------------
# Keller-Miksis
# ---------------------------------------------------------------------------------------


def test_rayleigh_factor():
    assert RAYLEIGH_FACTOR == pytest.approx(0.91468, abs=5e-6)


def test_rayleigh_limit():
    R0, p_inf, rho = 1e-3, 1e5, 1000.0
    p_g0 = 1e-3 * p_inf
    res = keller_miksis(R0, p_g0, p_inf, rho, c_l=1e6, method="LSODA")
    t_r = rayleigh_collapse_time(R0, rho, p_inf - p_g0)
    assert res["t_min"] == pytest.approx(t_r, rel=5e-3)
    assert res["R_min"] < 0.05 * R0


@pytest.mark.parametrize("c_l", [math.inf, 1e12])
def test_energy_conservation_incompressible(c_l):
    R0, p_inf, rho, kappa = 1e-3, 1e5, 1000.0, 1.4
    p_g0 = 0.1 * p_inf
    res = keller_miksis(R0, p_g0, p_inf, rho, c_l=c_l, kappa=kappa)
    R, Rdot = res["R"], res["Rdot"]
    volume = 4.0 / 3.0 * np.pi * R**3
    gas = p_g0 * (R0 / R) ** (3 * kappa) * volume / (kappa - 1.0)
    energy = 2.0 * np.pi * rho * R**3 * Rdot**2 + gas + p_inf * volume
    np.testing.assert_allclose(energy, energy[0], rtol=1e-6)
    assert np.isfinite(res["t_min"]) and res["R_min"] < 0.5 * R0


def test_small_oscillation_period():
    """Linear oscillation about equilibrium: omega^2 = 3 kappa p_inf / (rho R_e^2)."""
    R0, p_inf, rho, kappa, eps = 1e-3, 1e5, 1000.0, 1.4, 1e-4
    p_g0 = (1.0 - eps) * p_inf  # start at the maximum radius
    res = keller_miksis(R0, p_g0, p_inf, rho, c_l=math.inf, kappa=kappa, t_end=1e-3)
    r_e = R0 * (p_g0 / p_inf) ** (1.0 / (3.0 * kappa))
    half_period = np.pi / math.sqrt(3.0 * kappa * p_inf / (rho * r_e**2))
    assert res["t_min"] == pytest.approx(half_period, rel=1e-3)


def test_surface_tension_equilibrium_and_viscous_damping():
    R0, p_inf, rho, c, sigma = 1e-4, 1e5, 1000.0, 1450.0, 0.072
    res = keller_miksis(R0, p_inf + 2 * sigma / R0, p_inf, rho, c, sigma=sigma, t_end=1e-5)
    np.testing.assert_allclose(res["R"], R0, rtol=1e-9)
    inviscid = keller_miksis(R0, 0.5 * p_inf, p_inf, rho, c, t_end=3e-5)
    viscous = keller_miksis(R0, 0.5 * p_inf, p_inf, rho, c, mu=1e-3, t_end=3e-5)
    assert viscous["R_min"] > inviscid["R_min"]


def test_water_bubble_collapse_time():
    """R0 = 1 mm air bubble in water at 0.1 MPa: t_min = 93.02 us, R_min = 59.5 um."""
    res = keller_miksis(R0=1e-3, p_g0=1e3, p_inf=1e5, rho_l=1000.0, c_l=1450.0)
    t_r = rayleigh_collapse_time(1e-3, 1000.0, 1e5 - 1e3)
    assert res["t_min"] == pytest.approx(t_r, rel=0.03)
    assert res["t_min"] == pytest.approx(93.02e-6, rel=1e-3)
    assert res["R_min"] == pytest.approx(59.53e-6, rel=1e-3)
    r_at_min, rdot_at_min = res["sol"](res["t_min"])
    assert abs(rdot_at_min) < 1e-6 and r_at_min == pytest.approx(res["R_min"], rel=1e-12)
