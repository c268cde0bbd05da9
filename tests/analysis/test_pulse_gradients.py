"""Gradients of the implosion pulse's features through collapse and wall contact.

d(collapse spike, cavitation trough, first water-hammer peak, impulse)/d(wall thickness,
Young's modulus, yield stress, ovality, eccentricity, one Fourier mode's amplitude), by
forward mode (``jax.jacfwd``) against central finite differences (step 1e-3 of each value,
float64: a step that moves the predictor's peak many ramp steps, so that the differences see
the continuous peak that :func:`jaximplode.shell.peak_state` differentiates), within 10 %;
and reverse mode through the checkpointed blocks (one ``jax.vjp`` with a random cotangent
over the features, so one backward pass) against the forward Jacobian's transpose times that
cotangent, within 1e-6. The features are read in the windows of the nominal run
(:meth:`jaximplode.ImplosionDesign.nominal_pulse`); the finite differences run one after
another, each result printed as it comes.

- the coarse free field (``COARSE_FREE_FIELD`` with the shell contact on and an
  (n, m) = (2, 2) mode of 2 um) to 2.3 ms (3300 steps of about 0.73 us): its collapse onset
  (the mid-section 10 % in) is at 1.26 ms, the walls meet and the spike passes the sensor
  at 2.12 ms;
- the coarse experiment (the same 4.5 mm cells and shell mesh, the confinement as stated)
  to 7 ms, past its first water-hammer peak (about 4 ms after its onset, as run (ii)'s).

``slow``: ``python -m pytest -m slow -n0 -s tests/analysis/test_pulse_gradients.py``
(each case several compiles of the coupled run and its derivatives; see
``docs/method/pulse.md`` for the numbers measured).
"""

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode import ImplosionDesign

from ..coupling.helpers import COARSE_FREE_FIELD, implosion_case

MODE = "imperfections.modes=[{n = 2, m = 2, amplitude = 2.0e-6}]"
FREE_FIELD = (*COARSE_FREE_FIELD, "shell_contact.enabled=true", MODE)
EXPERIMENT = (
    "grid.cell_size=0.0045",
    "mesh.n_theta=16",
    "mesh.n_z=9",
    "grid.ratio=1.08",
    "loading.trigger_overpressure=0.05",
    "coupling.shell_substeps=3",
    MODE,
)
LEAVES = {
    "thickness": lambda p: p.tube.thickness,
    "E": lambda p: p.material.E,
    "yield_stress": lambda p: p.material.yield_stress,
    "ovality": lambda p: p.imperfections.ovality,
    "eccentricity": lambda p: p.imperfections.eccentricity,
    "mode_amplitude": lambda p: p.imperfections.amplitudes,
}


def _with(params, theta):
    """`params` with the six design leaves of `theta` (a dict of scalars)."""
    for k, get in LEAVES.items():
        v = theta[k] if k != "mode_amplitude" else get(params).at[0].set(theta[k])
        params = eqx.tree_at(get, params, v)
    return params


def _verify(case, t_end, n_steps, names):
    t0 = time.perf_counter()
    P = ImplosionDesign(case, t_end=t_end, n_steps=n_steps)
    p0 = P.nominal_params
    theta0 = {k: get(p0) if k != "mode_amplitude" else get(p0)[0] for k, get in LEAVES.items()}
    print(f"\nset-up {time.perf_counter() - t0:.0f} s, {P.n_steps} coupled steps", flush=True)
    t0 = time.perf_counter()
    feats, win = P.nominal_pulse()
    print(f"nominal run {time.perf_counter() - t0:.0f} s: onset {feats.onset * 1e3:.4f} ms")
    for n in ("spike", "trough", "water_hammer"):
        e = getattr(feats, n)
        print(
            f"  {n}: {e.value / 1e6:.4f} MPa at {e.time * 1e3:.4f} ms "
            f"(+{e.time_from_onset * 1e3:.4f} ms), rise {e.rise / 1e6:.4f} MPa, edge {e.at_edge}"
        )
    print(f"  impulse {feats.impulse:.3f} Pa s, positive {feats.positive_impulse:.3f} Pa s")
    print(f"  windows {jax.tree.map(np.asarray, win)}", flush=True)
    for n in names:
        if n in ("spike", "trough", "water_hammer"):
            assert getattr(feats, n).found, n

    def out(theta):
        m = P.pulse(_with(p0, theta), win)
        return jnp.stack([getattr(m, n) for n in names])

    t0 = time.perf_counter()
    Jf = jax.jit(jax.jacfwd(out))(theta0)
    jax.block_until_ready(Jf)
    print(f"jacfwd {time.perf_counter() - t0:.0f} s", flush=True)
    f = jax.jit(out)
    worst = 0.0
    for k in LEAVES:
        t0 = time.perf_counter()
        x = float(theta0[k])
        h = 1e-3 * abs(x)
        at = lambda v, k=k: dict(theta0, **{k: jnp.asarray(v, p0.tube.thickness.dtype)})
        up, dn = np.asarray(f(at(x + h))), np.asarray(f(at(x - h)))
        fd = (up - dn) / (2 * h)
        print(f"d / d {k} ({time.perf_counter() - t0:.0f} s):")
        for q, n in enumerate(names):
            ad = float(Jf[k][q])
            rel = abs(ad - fd[q]) / abs(fd[q])
            print(f"  d {n}: forward {ad:.5e}, central FD {fd[q]:.5e}, rel {rel:.2e}", flush=True)
            assert np.isfinite(ad)
            worst = max(worst, rel)
    print(f"worst relative error against FD {worst:.2e}", flush=True)
    # reverse mode through the checkpointed blocks: one backward pass of a random
    # cotangent (each feature scaled by its value) against the forward Jacobian's
    rng = np.random.default_rng(0)
    v = rng.normal(size=len(names)) / np.abs(np.asarray(f(theta0)))
    t0 = time.perf_counter()
    vjp = jax.jit(lambda th, c: jax.vjp(out, th)[1](c)[0])
    Jr = vjp(theta0, jnp.asarray(v, p0.tube.thickness.dtype))
    print(f"vjp {time.perf_counter() - t0:.0f} s")
    for k in LEAVES:
        fwd_v = float(np.dot(np.asarray(Jf[k]), v))
        print(f"  v . d/d {k}: reverse {float(Jr[k]):.10e}, forward {fwd_v:.10e}", flush=True)
        assert abs(float(Jr[k]) - fwd_v) <= 1e-6 * max(abs(fwd_v), 1e-30)
    assert worst < 0.10


@pytest.mark.slow
def test_peak_state_derivative_follows_the_peak():
    """The coupled run's start, the predictor's peak-load state
    (:func:`jaximplode.shell.peak_state`), differentiated in thickness against central
    differences of 1e-3 of the wall, a step that moves the ramp's peak about 57 steps: within
    5 %, and the same value as the peak step's. At the fixed peak step the derivative is
    about 20 times too large (the path runs fast along the mode at the limit point)."""
    from jaximplode.shell import peak_state

    P = ImplosionDesign(implosion_case("free-field", *FREE_FIELD), t_end=1e-4)
    p0 = P.nominal_params
    t0 = p0.tube.thickness

    def state(t):
        _, s = P.predictor(eqx.tree_at(lambda p: p.tube.thickness, p0, t))
        x, _, _ = peak_state(s, jnp.asarray(P.ramp.dt, s.x.dtype))
        return x, s.x_peak, s.t_peak

    f = jax.jit(state)
    (x, x_step, _), (dx, dx_step, _) = jax.jit(lambda t: jax.jvp(state, (t,), (jnp.ones_like(t),)))(
        t0
    )
    assert bool(jnp.all(x == x_step))
    h = 1e-3 * float(t0)
    up, dn = f(t0 + h), f(t0 - h)
    fd = (up[0] - dn[0]) / (2 * h)
    steps = float(up[2] - dn[2]) / P.ramp.dt
    err = float(jnp.linalg.norm(dx - fd) / jnp.linalg.norm(fd))
    err_step = float(jnp.linalg.norm(dx_step - fd) / jnp.linalg.norm(fd))
    print(f"peak moved {steps:.1f} steps; rel error {err:.3e}, at the fixed step {err_step:.3e}")
    assert abs(steps) > 10
    assert err < 0.05


@pytest.mark.slow
def test_free_field_pulse_gradients_match_central_differences():
    names = ("spike", "spike_smooth", "trough", "impulse", "positive_impulse")
    _verify(implosion_case("free-field", *FREE_FIELD), 2.3e-3, 3300, names)


@pytest.mark.slow
def test_experiment_pulse_gradients_match_central_differences():
    names = ("spike", "trough", "water_hammer", "water_hammer_smooth", "impulse")
    _verify(implosion_case("experiment", *EXPERIMENT), 7e-3, None, names)
