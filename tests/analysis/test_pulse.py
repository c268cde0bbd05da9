"""The pulse's features on synthetic sensor histories (CI, no simulation).

A confined trace (drawdown, collapse spike, cavitation trough, water-hammer peak) and a
free-field one, each a sum of Gaussians with known extrema, and a coupled run's record
(``data/experiment_coarse_sensor2.npz``, made by ``python -m tests.analysis.data.regenerate``:
sensor 2 of the coarse experiment of
``test_pulse_gradients.py``, float64, every fourth step): the host rule
(:func:`jaximplode.analysis.pulse_features`) finds each feature on its sample; a record cut
short flags the peak it misses; the prominence is scipy's; the traced hard measures in the
host's windows read the same numbers; the smooth measures bracket the hard ones and their
gradients, like the hard ones', match central finite differences (float64).
"""

import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.signal import peak_prominences

from jaximplode.analysis import (
    impulse,
    pressure_onset,
    pulse_features,
    pulse_measures,
    pulse_windows,
)
from jaximplode.analysis.prominence import local_maxima, prominences
from jaximplode.cases.implosion.report import collapse_onset, contact_time, pulse_summary
from jaximplode.errors import InputError

P0 = 3.7e6  # Pa, the hydrostatic start
T = np.linspace(0.0, 8e-3, 4001)  # s, 2 us samples
ONSET = 1.0e-3


def _g(t, a, t0, w):
    return a * np.exp(-0.5 * ((t - t0) / w) ** 2)


def _confined(t, spike=2.5e6, hammer=8.2e6, shift=0.0, xp=np):
    g = lambda a, t0, w: a * xp.exp(-0.5 * ((t - t0) / w) ** 2)
    return (
        P0
        - g(1.2e6, 1.3e-3, 1e-4)
        + g(spike, 1.5e-3 + shift, 3e-5)
        - g(3.0e6, 2.6e-3, 5e-4)
        + g(hammer, 5.0e-3 + shift, 4e-4)
    )


def _free(t):
    return P0 - _g(t, 1.2e6, 1.3e-3, 1e-4) + _g(t, 4.5e6, 1.5e-3, 3e-5) - _g(t, 5e5, 1.65e-3, 5e-5)


def test_prominence_is_scipys():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(size=400))
    x[100:104] = x[100] + 5.0  # a flat top
    k = local_maxima(x)
    np.testing.assert_allclose(prominences(x, k), peak_prominences(x, k)[0], rtol=1e-12)
    assert 101 in k  # the flat top at its middle sample, as scipy places it


def test_confined_pulse_features_and_times():
    f = pulse_features(T, _confined(T), onset=ONSET)
    for e, t0 in ((f.spike, 1.5e-3), (f.trough, 2.6e-3), (f.water_hammer, 5.0e-3)):
        assert e.found and not e.at_edge
        assert abs(e.time - t0) <= 4e-6  # within two samples of the Gaussian's centre
        assert e.time_from_onset == pytest.approx(e.time - ONSET)
        assert e.rise == pytest.approx(e.value - f.start)
    assert f.water_hammer.value == pytest.approx(P0 + 8.2e6, rel=2e-3)
    assert f.trough.value < P0 < f.spike.value < f.water_hammer.value
    s = f.summary("s2")
    assert s["water_hammer_pressure_s2"] == f.water_hammer.value
    assert s["spike_at_edge_s2"] == 0 and s["trough_time_from_onset_s2"] > 0


def test_a_peak_past_the_record_is_flagged_not_reported():
    n = int(np.searchsorted(T, 4.6e-3))  # the record stops on the water hammer's rise
    f = pulse_features(T[:n], _confined(T)[:n], onset=ONSET)
    assert f.spike.found and f.trough.found
    assert f.water_hammer.at_edge and not f.water_hammer.found
    assert np.isnan(f.water_hammer.value)
    assert f.covering_time() is None  # run longer
    full = pulse_features(T, _confined(T), onset=ONSET)
    assert full.covering_time(0.25) == pytest.approx(5.0e-3 + 0.25 * 4.0e-3, abs=1e-5)
    # a record that ends on the spike's rise: no spike, flagged
    n = int(np.searchsorted(T, 1.48e-3))
    f = pulse_features(T[:n], _confined(T)[:n], onset=ONSET)
    assert f.spike.at_edge and np.isnan(f.spike.value)


def test_a_coupled_confined_record():
    """The coarse experiment: onset 1.46 ms, the walls meet at 3.36 ms; the ringing on the
    water hammer's way up (up to 0.12 of the range) is neither the spike nor the peak."""
    d = np.load(pathlib.Path(__file__).parent / "data" / "experiment_coarse_sensor2.npz")
    H = {"t": d["t"], "r_min": d["r_min"]}
    onset = collapse_onset(H, 0.5 * (0.0381 - 0.00087), 0.1)
    contact = contact_time(H, 0.00087)
    f = pulse_features(d["t"], d["p"], onset=onset, contact=contact)
    assert onset == pytest.approx(1.464e-3, abs=1e-5) and contact == pytest.approx(
        3.36e-3, abs=1e-5
    )
    assert f.trough.value == pytest.approx(0.768e6, rel=1e-3)
    assert f.trough.time == pytest.approx(2.262e-3, abs=1e-5)
    assert f.spike.time == pytest.approx(3.590e-3, abs=1e-5) and f.spike.rise < 0
    assert f.water_hammer.value == pytest.approx(11.257e6, rel=1e-3)
    assert f.water_hammer.time_from_onset == pytest.approx(3.907e-3, abs=1e-5)
    # the same record stopped on the water hammer's rise
    n = int(np.searchsorted(d["t"], 5.0e-3))
    g = pulse_features(d["t"][:n], d["p"][:n], onset=onset, contact=contact)
    assert g.water_hammer.at_edge and np.isnan(g.water_hammer.value)


def test_free_field_has_spike_and_trough_and_no_water_hammer():
    f = pulse_features(T, _free(T), onset=ONSET, water_hammer=False)
    assert f.spike.found and abs(f.spike.time - 1.5e-3) <= 4e-6
    assert f.trough.found and 1.5e-3 < f.trough.time < 1.8e-3 and f.trough.value < P0
    assert not f.water_hammer.found and not f.water_hammer.at_edge


def test_pressure_onset_and_impulse():
    p = P0 - _g(T, 1.2e6, 1.3e-3, 1e-4)
    t_on = pressure_onset(T, p)
    # a drawdown of 1.2 MPa about 1.3 ms crosses 2 % of P0 at 1.3 ms - 2.36 sigma
    assert t_on == pytest.approx(1.3e-3 - 1e-4 * np.sqrt(-2 * np.log(0.02 * P0 / 1.2e6)), abs=3e-6)
    # a Gaussian's integral, sqrt(2 pi) a w, clipped windows included
    q = P0 + _g(T, 1e6, 4e-3, 2e-4)
    net, pos = impulse(T, q, (0.0, 8e-3), P0)
    assert net == pytest.approx(np.sqrt(2 * np.pi) * 1e6 * 2e-4, rel=1e-6)
    assert pos == pytest.approx(net, rel=1e-12)
    half, _ = impulse(T, q, (4e-3 + 1e-6, 8e-3), P0)  # a window end between two samples
    assert half == pytest.approx(0.5 * net - 1e6 * 1e-6, rel=1e-5)
    net, pos = impulse(T, P0 - _g(T, 1e6, 4e-3, 2e-4), (0.0, 8e-3), P0)
    assert pos == pytest.approx(0.0, abs=1e-9) and net < 0


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"prominence": 0.0}, "prominence"),
        ({"major": 0.01}, "major"),
        ({"spike_within": -1.0}, "spike_within"),
        ({"impulse_window": (2.0, 1.0)}, "impulse_window"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as e:
        pulse_features(T, _confined(T), onset=ONSET, **kwargs)
    assert e.value.field == field
    with pytest.raises(InputError):
        pulse_features(T[:10], _confined(T), onset=ONSET)


def test_report_summary_reads_the_finite_part():
    p = _confined(T)
    p[3000:] = np.nan  # the run went unphysical at 6 ms
    s = pulse_summary(T, {"s2": p}, ONSET, True)
    assert s["water_hammer_pressure_s2"] == pytest.approx(P0 + 8.2e6, rel=2e-3)
    assert np.isnan(pulse_summary(T, {"s2": _free(T)}, ONSET, False)["water_hammer_pressure_s2"])


@pytest.fixture(scope="module")
def traced():
    """The traced measures of the confined trace as a function of (spike amplitude (Pa),
    water-hammer amplitude (Pa), time shift (s)), in the nominal trace's windows."""
    f = pulse_features(T, _confined(T), onset=ONSET)
    w = pulse_windows(T, _confined(T), f, dtype=jnp.float64)
    t = jnp.asarray(T)

    def measures(theta):
        p = _confined(t, theta[0], theta[1], theta[2], xp=jnp)
        return pulse_measures({"t": t, "sensors": p[:, None]}, w)

    return f, w, jax.jit(measures), jax.jit(jax.jacfwd(measures))


def test_traced_hard_measures_read_the_host_features(traced):
    f, w, measures, _ = traced
    m = measures(jnp.asarray([2.5e6, 8.2e6, 0.0]))
    assert float(m.spike) == pytest.approx(f.spike.value, rel=1e-12)
    assert float(m.trough) == pytest.approx(f.trough.value, rel=1e-12)
    assert float(m.water_hammer) == pytest.approx(f.water_hammer.value, rel=1e-12)
    assert float(m.impulse) == pytest.approx(f.impulse, rel=1e-9)
    assert float(m.positive_impulse) == pytest.approx(f.positive_impulse, rel=1e-9)
    # the smooth maximum lies above the hard one by at most width ln(n)
    n = np.sum((T >= float(w.spike[0])) & (T <= float(w.spike[1])))
    width = float(w.spike_width)
    assert float(m.spike) <= float(m.spike_smooth) <= float(m.spike) + width * np.log(n)
    assert float(m.trough) - width * np.log(n) <= float(m.trough_smooth) <= float(m.trough)
    assert abs(float(m.water_hammer_time) - 5.0e-3) < 4e-6


def test_measure_gradients_match_central_differences(traced):
    _, _, measures, jac = traced
    theta = jnp.asarray([2.5e6, 8.2e6, 3e-6])  # shifted off the sample grid
    J = jac(theta)
    steps = (1e2, 1e2, 1e-8)
    names = ("spike", "spike_smooth", "spike_time", "trough", "water_hammer_smooth", "impulse")
    for k, h in enumerate(steps):
        e = jnp.zeros(3).at[k].set(h)
        up, dn = measures(theta + e), measures(theta - e)
        for name in names:
            fd = (float(getattr(up, name)) - float(getattr(dn, name))) / (2 * h)
            ad = float(getattr(J, name)[k])
            # float64 rounding in the sums, over the step: the floor of a zero derivative
            scale = max(abs(fd), 1e-10 * abs(float(getattr(up, name))) / h)
            assert abs(ad - fd) <= 1e-4 * scale, (name, k, ad, fd)


def test_an_absent_feature_sends_no_nan_into_reverse_mode():
    """The free field's empty water-hammer window: its measures are NaN, and the reverse
    pass of another measure stays finite."""
    f = pulse_features(T, _free(T), onset=ONSET, water_hammer=False)
    w = pulse_windows(T, _free(T), f, dtype=jnp.float64)
    t = jnp.asarray(T)

    def m(a):
        p = jnp.asarray(_free(T)) + a * jnp.exp(-0.5 * ((t - 1.5e-3) / 3e-5) ** 2)
        return pulse_measures({"t": t, "sensors": p[:, None]}, w)

    out = m(0.0)
    assert np.isnan(float(out.water_hammer)) and np.isnan(float(out.water_hammer_smooth))
    g = jax.grad(lambda a: m(a).spike_smooth + 0.0 * m(a).impulse)(0.0)
    assert np.isfinite(float(g)) and float(g) == pytest.approx(1.0, rel=1e-2)
