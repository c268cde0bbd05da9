"""``jaximplode.workflows.fit``: Levenberg-Marquardt fits of Params to a sensor trace.

- CI (analytic trace problems: a compile of the shell or the coupled step alone takes a
  minute or more on two cores): a linear model's estimates and covariance against the exact
  least-squares solution and ``s^2 (X^T X)^-1``, its sigmas against the spread of a Monte
  Carlo of noisy records; a model that sees only a sum reports both terms not identified,
  naming the combination; a pressure pulse with 2 % noise and a 0.1 ms offset, fitted from a
  start 50 % off, is recovered within 10 % and 2 sigma, and its figures are written; bad
  records and keys exit 2 (``jaximplode fit``) or raise ``InputError`` before any compile.
- slow: the shell alone on the predictor's volume-controlled ramp (its load pressure the
  sensor) recovers its wall; the coupled fit of the coarse free-field
  specimen to a record of its own model; the acceptance run (``benchmarks/fit.py``: a
  record made finer, fitted on the coarse model).
"""

import json
import pathlib
import subprocess
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.cli import main
from jaximplode.errors import InputError
from jaximplode.workflows.coarse import SHELL_ONLY as SHELL_SETS
from jaximplode.workflows.fit import fit, read_trace
from jaximplode.workflows.fit_cli import plot_fit, plot_path

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _leaf(tree, key):
    for part in key.split("."):
        tree = getattr(tree, part)
    return float(tree)


class _Two(eqx.Module):
    a: jax.Array
    b: jax.Array


class _Linear:
    """``p(t) = a (1 + t) + b |t - 1/2|`` (Pa) on a fine time grid; `sum_only` gives
    ``(a + b) f1(t)``, which no record can split."""

    sensor_names = ("s",)

    def __init__(self, a, b, sum_only=False):
        self.nominal_params = _Two(jnp.asarray(a), jnp.asarray(b))
        self.sum_only = sum_only

    def trace(self, p):
        t = jnp.linspace(0.0, 1.0, 2001)
        # both piecewise linear on the grid's knots: interpolation between them is exact
        f1, f2 = 1.0 + t, jnp.abs(t - 0.5)
        s = (p.a + p.b) * f1 if self.sum_only else p.a * f1 + p.b * f2
        return {"t": t, "sensors": s[:, None]}


def test_linear_fit_estimates_and_covariance_are_exact_least_squares():
    rng = np.random.default_rng(1)
    t = np.linspace(0.05, 0.95, 60)  # on the model's grid knots' span: interp is exact
    X = np.stack([1.0 + t, np.abs(t - 0.5)], axis=1)
    truth = np.array([2.0e5, 5.0e4])
    sd = 4.0e3
    p = X @ truth + rng.normal(0.0, sd, t.size)
    res = fit(_Linear(1.5e5, 7.5e4), t, p, params=("a", "b"), fit_offset=False)
    beta, *_ = np.linalg.lstsq(X, p, rcond=None)
    resid = p - X @ beta
    s2 = resid @ resid / (t.size - 2)
    C = s2 * np.linalg.inv(X.T @ X)
    est = np.array([res.estimate["a"], res.estimate["b"]])
    print(f"\nestimate {est}, exact {beta}; cov {res.covariance.ravel()}, exact {C.ravel()}")
    assert res.converged
    np.testing.assert_allclose(est, beta, rtol=1e-6)
    np.testing.assert_allclose(res.covariance, C, rtol=1e-4, atol=1e-4 * np.abs(C).max())
    # the Monte Carlo spread of the exact estimates over fresh noise: the reported sigmas
    # (from one record's residual variance) within 15 %
    draws = X @ truth + rng.normal(0.0, sd, (4000, t.size))
    mc = np.linalg.lstsq(X, draws.T, rcond=None)[0].std(axis=1)
    sig = np.array([res.sigma["a"], res.sigma["b"]])
    print(f"sigma {sig}, Monte Carlo {mc}")
    np.testing.assert_allclose(sig, mc, rtol=0.15)
    assert all(res.identified.values())


def test_a_record_that_sees_only_a_sum_reports_both_not_identified():
    t = np.linspace(0.05, 0.95, 50)
    p = 3.0e5 * (1.0 + t) + np.random.default_rng(2).normal(0.0, 3e3, t.size)
    res = fit(_Linear(1.0e5, 1.0e5, sum_only=True), t, p, params=("a", "b"), fit_offset=False)
    print(f"\n{res.not_identified}, weakest {res.weakest}")
    assert not res.identified["a"] and not res.identified["b"]
    c = res.weakest["coefficients"]
    # the unseen direction is the difference of the two relative changes
    assert abs(abs(c["a"]) - abs(c["b"])) < 0.05 and c["a"] * c["b"] < 0
    assert "da" in res.not_identified["a"]["combination"]
    assert res.weakest["relative_sigma"] > 10.0
    assert res.sigma["a"] > res.estimate["a"] and res.sigma["b"] > res.estimate["b"]


class _Pulse:
    """A pressure pulse on a hydrostatic level, ``p0 + A exp(-((t - t_c) / w)^2)`` (Pa,
    s), its samples past 9 ms marked invalid (as a run's steps past its end)."""

    sensor_names = ("s",)

    def __init__(self, A, w):
        self.nominal_params = _Two(jnp.asarray(A), jnp.asarray(w))

    def trace(self, p):
        t = jnp.linspace(0.0, 1e-2, 400)
        s = 1e5 + p.a * jnp.exp(-(((t - 3e-3) / p.b) ** 2))
        return {"t": t, "sensors": s[:, None], "valid": t < 9e-3}


def test_pulse_fit_recovers_amplitude_width_and_offset(tmp_path):
    """Through the same code as the coupled fit: a record with 2 % noise and a 0.1 ms
    offset, fitted from a start 50 % off, recovers each parameter within 10 % and 2 sigma;
    the figures are written."""
    model = _Pulse(2e5, 1e-3)
    h = model.trace(model.nominal_params)
    t = np.linspace(1e-3, 7e-3, 150)
    clean = np.interp(t - 1e-4, np.asarray(h["t"]), np.asarray(h["sensors"][:, 0]))
    p = clean + np.random.default_rng(0).normal(0.0, 0.02 * clean.max(), t.size)
    x0 = {"a": 3e5, "b": 1.5e-3, "offset": 0.5e-4}
    res = fit(model, t, p, params=("a", "b"), x0=x0)
    truth = {"a": 2e5, "b": 1e-3, "offset": 1e-4}
    print(f"\n{res.estimate}\n{res.sigma}")
    assert res.converged and all(res.identified.values())
    for k, v in truth.items():
        err = abs(res.estimate[k] - v)
        assert err <= 0.1 * v and err <= 2.0 * res.sigma[k], k
    # the residuals' own scale: the noise (2 % of the peak) within 10 %
    assert abs(res.noise_estimate / (0.02 * clean.max()) - 1.0) < 0.1
    assert len(res.path) >= 3 and res.path[-1]["cost"] < res.path[0]["cost"]
    for f, name in ((plot_fit, "fit.png"), (plot_path, "fit_path.png")):
        assert f(res, tmp_path / name).stat().st_size > 0


class _ShellRamp:
    """The shell alone on the predictor's volume-controlled ramp (:mod:`jaximplode.shell
    .collapse`); the "sensor" is the ramp's load pressure (Pa), which follows the wall's
    stiffness. A short ramp on the coarsest mesh, saved every `every` steps."""

    sensor_names = ("load",)

    def __init__(self, *sets, n_save=40):
        from jaximplode import Discretisation, Params
        from jaximplode.builders import shell_model
        from jaximplode.cases import shell_cases as SC
        from jaximplode.shell.collapse import ramp_settings

        from ..coupling.helpers import implosion_case

        case = implosion_case("free-field", *SHELL_SETS, *sets)
        self.disc = Discretisation.from_case(case, "float64")
        self.nominal_params = Params.from_case(case).astype("float64")
        model = shell_model(self.nominal_params, self.disc, contact=False)
        self.ramp = ramp_settings(model, **SC.ramp_options(case))
        self.n_save = n_save
        self.every = -(-int(self.ramp.ramp_time / self.ramp.dt) // n_save)

    def trace(self, params):
        from jaximplode.builders import shell_model
        from jaximplode.shell.collapse import ramp_load
        from jaximplode.shell.dynamics import init_state, simulate

        model = shell_model(params, self.disc, contact=False)
        load = ramp_load(model, self.ramp)
        dt, damp = (jnp.asarray(v, model.X.dtype) for v in (self.ramp.dt, self.ramp.damping))
        s0 = init_state(model, load, dt=self.ramp.dt)
        _, h = simulate(
            model, s0, load, dt=dt, n_save=self.n_save, save_every=self.every, damping=damp
        )
        return {"t": h["t"], "sensors": h["p"][:, None]}


@pytest.mark.slow
def test_shell_ramp_fit_recovers_the_wall():
    """The shell alone (its compile alone takes about a minute on two cores, hence slow):
    a record with 2 % noise, fitted from a wall 50 % thicker. No offset: the ramp's load is
    piecewise linear in time, so a shift in time and a change of the wall's stiffness look
    alike to it (the offset is the pulse's and the coupled fits')."""
    truth = _ShellRamp()
    h = jax.jit(truth.trace)(truth.nominal_params)
    tm, pm = np.asarray(h["t"]), np.asarray(h["sensors"][:, 0])
    t = np.linspace(0.1 * tm[-1], 0.9 * tm[-1], 120)
    clean = np.interp(t, tm, pm)
    p = clean + np.random.default_rng(3).normal(0.0, 0.02 * np.abs(clean).max(), t.size)
    v = _leaf(truth.nominal_params, "tube.thickness")
    # the same ramp (the record's protocol), from a start 50 % off
    x0 = {"tube.thickness": 1.5 * v}
    res = fit(truth, t, p, params=("tube.thickness",), fit_offset=False, x0=x0, max_steps=25)
    print(f"\n{res.estimate}\nsigma {res.sigma}\n{res.not_identified}")
    err = abs(res.estimate["tube.thickness"] - v)
    assert res.identified["tube.thickness"]
    assert err <= 0.1 * v and err <= 2.0 * res.sigma["tube.thickness"]


def _csv(path, text):
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    "text, args, field",
    [
        ("t,p\n0,1\n1,x\n", [], "--trace"),
        ("0,1\n2,1\n1,1\n3,1\n4,1\n5,1\n", [], "t_meas"),
        ("0,1\n1,nan\n2,1\n3,1\n4,1\n5,1\n", [], "p_meas"),
        ("0,1,2\n1,1,2\n", [], "--trace"),
        ("0,1\n1,1\n2,1\n3,1\n4,1\n5,1\n", ["--params", "tube.thicknes"], "params"),
        ("0,1\n1,1\n2,1\n3,1\n4,1\n5,1\n", ["--sensor", "sensor9"], "sensor"),
    ],
)
def test_bad_input_exits_2_naming_the_field(tmp_path, capsys, text, args, field):
    path = _csv(tmp_path / "rec.csv", text)
    code = main(["fit", "free-field", "--trace", path, "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    print(err)
    assert code == 2 and f"error: {field}" in err


def test_bad_python_input_raises_before_any_compile(tmp_path):
    t, p = np.linspace(0, 1, 10), np.ones(10)
    lin = _Linear(1.0, 1.0)
    for kwargs, field in (
        ({"params": ("c",)}, "params"),
        ({"params": ("a",), "bounds": {"a": (2.0, 3.0)}}, "x0['a']"),
        ({"params": ("a",), "x0": {"z": 1.0}}, "x0"),
        ({"params": ("a",), "noise": -1.0}, "noise"),
        ({"params": ("a",), "sensor": "q"}, "sensor"),
    ):
        with pytest.raises(InputError) as e:
            fit(lin, t, p, **kwargs)
        assert e.value.field == field
    with pytest.raises(InputError):
        read_trace(tmp_path / "missing.csv")


@pytest.mark.slow
def test_coupled_fit_recovers_its_own_record():
    """The coarse free-field specimen fitted to its own model's record (2 % noise, 50 us
    offset) from 1.2x its wall and eccentricity: a short run of 400 steps, the loading
    phase, whose level is the collapse pressure."""
    from jaximplode import ImplosionDesign

    from ..coupling.helpers import COARSE_FREE_FIELD, implosion_case

    keys = ("imperfections.eccentricity", "tube.thickness")
    P = ImplosionDesign(implosion_case("free-field", *COARSE_FREE_FIELD), n_steps=400)
    h = jax.jit(P.trace)(P.nominal_params)
    tm, pm = np.asarray(h["t"]), np.asarray(h["sensors"][:, 0])
    tau = 0.05 * tm[-1]
    t = np.linspace(0.1 * tm[-1], 0.9 * tm[-1], 100)
    clean = np.interp(t - tau, tm, pm)
    p = clean + np.random.default_rng(4).normal(0.0, 0.02 * (clean.max() - clean.min()), t.size)
    truth = {k: _leaf(P.nominal_params, k) for k in keys} | {"offset": tau}
    x0 = {k: 1.2 * v if k != "offset" else 0.5 * v for k, v in truth.items()}
    res = fit(P, t, p, params=keys, x0=x0, max_steps=12)
    print(f"\n{res.estimate}\n{res.sigma}\n{res.not_identified}")
    for k, v in truth.items():
        if res.identified[k]:
            err = abs(res.estimate[k] - v)
            assert err <= 0.1 * abs(v) and err <= 2.0 * res.sigma[k], k
    assert any(res.identified[k] for k in keys)


@pytest.mark.slow
def test_acceptance_run_recovers_a_finer_record():
    """``benchmarks/fit.py`` as it stands (its own process)."""
    out = "test_fit_acceptance.json"
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "fit.py"), "--out", out], check=True)
    report = json.loads((ROOT / "benchmarks" / "results" / out).read_text())
    print(json.dumps(report["checks"], indent=1), report["fit_wall_s"])
    assert report["passed"]
