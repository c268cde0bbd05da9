"""Fit parameters of a run to a measured sensor trace: :func:`fit`.

The model is any *trace problem*: an object with ``nominal_params`` (a pytree, usually
:class:`~jaximplode.params.Params`), ``sensor_names`` and a traced ``trace(params)``
returning ``"t"`` ``(n,)`` (s), ``"sensors"`` ``(n, n_sensors)`` (Pa), optionally
``"valid"`` ``(n,)`` and ``"result"`` (0 while the run stayed physical), as
:class:`~jaximplode.ImplosionDesign` does (its predictor and coupled run both traced). A case
(name, TOML path or dict) is turned into an ``ImplosionDesign`` long enough for the record.

Weighted residuals, for record samples ``(t_i, p_i)``, fitted leaves ``x`` and a time offset
``tau`` (s; the record lags the model by ``tau``)::

    r_i = (m(t_i - tau; x) - p_i) / w,

``m`` the model's sensor pressure (absolute, or its rise above its first record when
``rise``) interpolated linearly in time (``jnp.interp``, differentiable in ``x`` and in
``tau``), ``w`` (Pa) a noise scale. Each fitted quantity lives between bounds ``(lo, hi)`` by
the scaled logistic transform ``x = lo + (hi - lo) sigmoid(u)``, so the solver works on an
unbounded ``u`` of order one. The least-squares problem in ``u`` is solved by
Levenberg-Marquardt (Levenberg 1944; Marquardt 1963; Moré 1978, the trust-region form of
``optimistix.LevenbergMarquardt``), stepped on the host with optimistix's
``init``/``step``/``terminate`` so that each accepted iterate is recorded. The Jacobian is
forward mode: the residual carries a ``jax.custom_jvp`` whose rule evaluates the residual
and its full Jacobian in one ``jax.jacfwd`` pass (one primal run and one tangent per fitted
quantity), which the solver's linearisation then reuses. The covariance, standard deviations
and identifiability of the estimates are :mod:`jaximplode.workflows.fit_report`'s.
"""

from __future__ import annotations

import math
import pathlib
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from ._common import check_keys, get_leaf, implosion_case, with_leaves
from .fit_report import FitResult, summarise

__all__ = ["DEFAULT_PARAMS", "OFFSET", "fit", "read_trace", "check_record"]

DEFAULT_PARAMS = ("imperfections.ovality", "imperfections.eccentricity", "tube.thickness")
# the name of the record's time offset among the fitted quantities
OFFSET = "offset"
# default bounds of a leaf: a decade either side of its start; of the offset: a quarter of
# the record's span either side of zero
_DECADE = 10.0
_OFFSET_FRACTION = 0.25


def read_trace(path) -> tuple[np.ndarray, np.ndarray]:
    """The record of a CSV file: two columns, time (s) and pressure (Pa), comma-separated,
    one optional header line; returns ``(t, p)`` as float64 arrays after
    :func:`check_record`. Raises ``InputError`` (field ``--trace``) for a file that cannot
    be read or parsed."""
    path = pathlib.Path(path)
    field = "--trace"
    if not path.is_file():
        hint = "no such file" if not path.exists() else "not a regular file"
        raise InputError(field, str(path), "a CSV file of time (s), pressure (Pa)", hint=hint)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(field, str(path), "a readable UTF-8 CSV file", hint=str(exc)) from None
    rows = [ln.strip() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    data = []
    for k, ln in enumerate(rows):
        cells = [c.strip() for c in ln.split(",")]
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            if k == 0:  # a header line
                continue
            raise InputError(
                field, str(path), "rows of two numbers: time (s), pressure (Pa)", hint=ln[:80]
            ) from None
        if len(vals) != 2:
            raise InputError(
                field, str(path), "two columns: time (s), pressure (Pa)", hint=f"row {ln[:80]!r}"
            )
        data.append(vals)
    if not data:
        raise InputError(field, str(path), "a CSV file with rows of time (s), pressure (Pa)")
    a = np.asarray(data, np.float64)
    return check_record(a[:, 0], a[:, 1], n_fitted=1)


def check_record(t, p, *, n_fitted: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Check a record on the host: `t` (s) and `p` (Pa) one-dimensional of one length,
    finite, `t` strictly increasing, more samples than `n_fitted` + 1. Returns float64
    copies; raises ``InputError``."""
    t = np.asarray(t, np.float64)
    p = np.asarray(p, np.float64)
    if t.ndim != 1 or p.ndim != 1 or t.shape != p.shape:
        raise InputError("t_meas, p_meas", (t.shape, p.shape), "two 1-D arrays of one length")
    if t.size < n_fitted + 2:
        raise InputError("t_meas", t.size, f"at least {n_fitted + 2} samples")
    for name, a in (("t_meas", t), ("p_meas", p)):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise InputError(name, float(a[bad[0]]), "finite numbers", hint=f"sample {bad[0]}")
    steps = np.diff(t)
    if not np.all(steps > 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise InputError(
            "t_meas",
            float(t[k + 1]),
            "strictly increasing times",
            hint=f"sample {k + 1} after {float(t[k])!r}",
        )
    return t, p


def _check_keys(base, keys) -> None:
    check_keys(base, keys, reserved=(OFFSET,))


def _default_bounds(name: str, start: float, span: float) -> tuple[float, float]:
    if name == OFFSET:
        return (-_OFFSET_FRACTION * span, _OFFSET_FRACTION * span)
    if start > 0:
        return (start / _DECADE, start * _DECADE)
    if start < 0:
        return (start * _DECADE, start / _DECADE)
    raise InputError(f"bounds[{name!r}]", None, "bounds (lo, hi) for a leaf that starts at 0")


def _problem_of(problem_or_case, t_meas, offset_hi, keys, sensor, sets, dtype, options):
    """A trace problem as it is, or an ImplosionDesign of a case covering the record (its
    keys and sensor checked on the host first, before the design's predictor runs)."""
    if hasattr(problem_or_case, "trace") and hasattr(problem_or_case, "nominal_params"):
        if sets:
            raise InputError("sets", list(sets), "none with a built problem (pass a case)")
        return problem_or_case
    from ..cases import implosion_kind as IK
    from ..design import ImplosionDesign
    from ..params import Params

    if not isinstance(problem_or_case, dict | str | pathlib.Path):
        raise InputError(
            "problem_or_case",
            type(problem_or_case).__name__,
            "a case (name, TOML path, dict) or an object with trace() and nominal_params",
        )
    case = implosion_case(problem_or_case, sets, purpose="fit runs the coupled model")
    _check_keys(Params.from_case(case), keys)
    names = tuple(IK.sensor_table(case))
    if sensor is not None and sensor not in names:
        raise InputError("sensor", sensor, ", ".join(names))
    opts = dict(options or {})
    # the model's run covers the latest record time under the widest offset allowed
    opts.setdefault("t_end", float(t_meas[-1]) + max(float(offset_hi), 0.0) * 1.05)
    return ImplosionDesign(case, dtype=dtype, **opts)


def _curve(problem, keys, col, rise, base, x, t_meas):
    """The model at the record's times (traced): ``x`` holds the leaves, then the offset."""
    n = len(keys)
    params = with_leaves(base, keys, [x[i] for i in range(n)])
    tau = x[n] if x.shape[0] > n else jnp.zeros((), x.dtype)
    h = problem.trace(params)
    t = jnp.asarray(h["t"])
    s = jnp.asarray(h["sensors"])[:, col]
    if "valid" in h:
        # steps past the run's end hold its last valid sample
        valid = jnp.asarray(h["valid"])
        last = jnp.maximum(jnp.sum(valid) - 1, 0)
        t = jnp.where(valid, t, t[last])
        s = jnp.where(valid, s, s[last])
    if rise:
        s = s - s[0]
    m = jnp.interp(t_meas.astype(t.dtype) - tau.astype(t.dtype), t, s)
    ok = jnp.asarray(h.get("result", 0)) == 0
    return jnp.where(ok, m, jnp.nan)


def fit(
    problem_or_case,
    t_meas,
    p_meas,
    *,
    params=DEFAULT_PARAMS,
    fit_offset: bool = True,
    rise: bool = False,
    bounds: dict | None = None,
    x0: dict | None = None,
    sensor: str | None = None,
    noise: float | None = None,
    max_steps: int = 30,
    rtol: float = 1e-5,
    atol: float = 1e-8,
    sets=(),
    dtype: str = "float64",
    design_options: dict | None = None,
    max_rel_sigma: float = 0.1,
    max_correlation: float = 0.99,
    progress=None,
) -> FitResult:
    """Fit `params` (and the record's time offset) to a measured sensor trace.

    **Arguments:**

    - `problem_or_case`: a trace problem (see the module docstring; e.g. an
      :class:`~jaximplode.ImplosionDesign`) or an ``implosion`` case (name, TOML path or
      dict, with `sets` applied; its ``ImplosionDesign`` runs to the record's last time
      plus the largest offset allowed, in `dtype`, with `design_options` passed on).
    - `t_meas` ``(n,)`` (s, strictly increasing, in the model's clock up to the offset),
      `p_meas` ``(n,)`` (Pa: absolute, or the rise above the record's start if `rise`).
    - `params`: dotted keys of scalar leaves of the problem's ``nominal_params``.
    - `fit_offset`: also fit ``tau`` (s): the record at ``t`` is the model at ``t - tau``.
    - `bounds`: ``{key: (lo, hi)}`` (keys as in `params`, or ``"offset"``); default a decade
      either side of the start for a leaf, a quarter of the record's span either side of 0
      for the offset.
    - `x0`: ``{key: start}``; default the nominal leaves, and an offset of 0.
    - `sensor`: a name of the problem's ``sensor_names`` (default the first).
    - `noise` (Pa): the residuals' weight ``w``; default 1 % of the record's range. The
      covariance scales by the residuals' own variance, so ``w`` does not change the
      reported sigmas.
    - `max_steps`, `rtol`, `atol`: the solver's step limit and its Cauchy tolerances (on
      the transformed quantities and the weighted residuals).
    - `max_rel_sigma`, `max_correlation`: the identifiability thresholds of
      :func:`~jaximplode.workflows.fit_report.summarise`.
    - `progress`: ``None``, or a callable given each accepted iterate's path entry.

    Returns a :class:`~jaximplode.workflows.fit_report.FitResult`. Raises ``InputError``
    for bad input, before any compile.
    """
    import optimistix as optx

    t_meas, p_meas = check_record(t_meas, p_meas, n_fitted=len(tuple(params)) + fit_offset)
    keys = tuple(params)
    names = keys + ((OFFSET,) if fit_offset else ())
    span = float(t_meas[-1] - t_meas[0])
    bounds = dict(bounds or {})
    x0 = dict(x0 or {})
    for d, what in ((bounds, "bounds"), (x0, "x0")):
        for k in d:
            if k not in names:
                raise InputError(what, k, "keys among " + ", ".join(names))
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise InputError("max_steps", max_steps, "an integer >= 1")
    if noise is not None and not (math.isfinite(noise) and noise > 0):
        raise InputError("noise", noise, "> 0 Pa")
    for name, v in (("rtol", rtol), ("atol", atol)):
        if not (math.isfinite(v) and v >= 0):
            raise InputError(name, v, ">= 0")
    off_hi = bounds.get(OFFSET, _default_bounds(OFFSET, 0.0, span))[1] if fit_offset else 0.0
    problem = _problem_of(
        problem_or_case, t_meas, off_hi, keys, sensor, sets, dtype, design_options
    )
    base = problem.nominal_params
    _check_keys(base, keys)
    sensor_names = tuple(problem.sensor_names)
    if sensor is None:
        sensor = sensor_names[0]
    if sensor not in sensor_names:
        raise InputError("sensor", sensor, ", ".join(sensor_names))
    col = sensor_names.index(sensor)
    dt = jnp.asarray(get_leaf(base, keys[0])).dtype
    start = {k: float(get_leaf(base, k)) for k in keys} | {OFFSET: 0.0}
    start |= {k: float(v) for k, v in x0.items()}
    lo, hi, xs = [], [], []
    for k in names:
        b = bounds.get(k) or _default_bounds(k, start[k], span)
        if not (len(b) == 2 and all(math.isfinite(float(v)) for v in b) and b[0] < b[1]):
            raise InputError(f"bounds[{k!r}]", b, "(lo, hi), finite, lo < hi")
        if not b[0] < start[k] < b[1]:
            raise InputError(f"x0[{k!r}]", start[k], f"strictly inside its bounds {tuple(b)}")
        lo.append(float(b[0]))
        hi.append(float(b[1]))
        xs.append(start[k])
    lo_a, hi_a = np.asarray(lo), np.asarray(hi)
    u0 = np.log((np.asarray(xs) - lo_a) / (hi_a - np.asarray(xs)))
    w = float(noise) if noise is not None else 0.01 * float(np.ptp(p_meas) or abs(p_meas[0]) or 1)

    lo_j, hi_j = jnp.asarray(lo_a, dt), jnp.asarray(hi_a, dt)
    to_x = lambda u: lo_j + (hi_j - lo_j) * jax.nn.sigmoid(u)

    def residual(u, args):
        tm, pm, wt = args
        return (_curve(problem, keys, col, rise, base, to_x(u), tm) - pm) / wt

    @jax.custom_jvp
    def with_jac(u, args):
        r = residual(u, args)
        return r, jnp.zeros(r.shape + u.shape, r.dtype)

    @with_jac.defjvp
    def _with_jac_jvp(primals, tangents):
        u, args = primals
        du = tangents[0]
        J, r = jax.jacfwd(lambda v: (residual(v, args),) * 2, has_aux=True)(u)
        return (r, J), (J @ du, jnp.zeros_like(J))

    def fn(u, args):
        r, J = with_jac(u, args)
        return r, J

    args = (jnp.asarray(t_meas, dt), jnp.asarray(p_meas, dt), jnp.asarray(w, dt))
    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol)
    options, tags = {"jac": "fwd"}, frozenset()
    u = jnp.asarray(u0, dt)
    f_struct, aux_struct = jax.eval_shape(fn, u, args)
    state = solver.init(fn, u, args, options, f_struct, aux_struct, tags)
    step = eqx.filter_jit(lambda u, s, a: solver.step(fn, u, a, options, s, tags))

    if progress is not None:  # the step's compile as a line of its own (the loop reuses it)
        from ..progress import Progress

        Progress().compile("the fit step (the model and its Jacobian)", step, u, state, args)
    t0 = time.perf_counter()
    path, n_steps, n_acc = [], 0, 0
    while n_steps < max_steps:
        u, state, _ = step(u, state, args)
        n_steps += 1
        if int(state.num_accepted_steps) > n_acc:
            n_acc = int(state.num_accepted_steps)
            r = np.asarray(state.f_info.residual)
            entry = {
                "step": n_steps,
                "wall_s": time.perf_counter() - t0,
                "cost": 0.5 * float(np.sum(r * r)),
                "x": dict(zip(names, np.asarray(to_x(u)).tolist(), strict=True)),
            }
            path.append(entry)
            if progress is not None:
                progress(entry)
        done, result = solver.terminate(fn, u, args, options, state, tags)
        if bool(done):
            break
    wall = time.perf_counter() - t0
    converged = bool(done) and result == optx.RESULTS.successful
    u_hat = np.asarray(u, np.float64)
    r = np.asarray(state.f_info.residual, np.float64)
    J_u = np.asarray(state.aux, np.float64)
    s = 1.0 / (1.0 + np.exp(-u_hat))
    x_hat = lo_a + (hi_a - lo_a) * s
    dxdu = (hi_a - lo_a) * s * (1.0 - s)
    model = p_meas + w * r
    return summarise(
        names=names,
        x=x_hat,
        dxdu=dxdu,
        J_u=J_u,
        r=r,
        noise=w,
        span=span,
        bounds=list(zip(lo, hi, strict=True)),
        start=xs,
        t=t_meas,
        p=p_meas,
        model=model,
        path=path,
        n_steps=n_steps,
        converged=converged,
        wall_s=wall,
        rise=rise,
        sensor=sensor,
        max_rel_sigma=max_rel_sigma,
        max_correlation=max_correlation,
    )
