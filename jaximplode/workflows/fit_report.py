"""The estimates of a fit and their uncertainty: :func:`summarise`, :class:`FitResult`.

Linearised least-squares statistics (Bates & Watts, *Nonlinear Regression Analysis and Its
Applications*, 1988, ch. 2): with weighted residuals ``r`` (n of them), ``k`` fitted
quantities and the Jacobian ``J_x = dr/dx`` in physical units at the estimate (the solver's
``J_u = dr/du`` times ``du/dx`` of the bounding transform: the delta method),

    s^2 = |r|^2 / (n - k),    C = s^2 (J_x^T J_x)^-1,    sigma_i = sqrt(C_ii),

the residual variance ``s^2`` standing in for the noise's, so the reported sigmas do not
depend on the weight's scale. ``C`` is formed through the SVD of the Jacobian in *relative*
units, ``J_rel = J_x diag(scale)`` (``scale`` a leaf's magnitude at the estimate; for the
time offset the larger of its magnitude and 1 % of the record's span), with its singular
values floored at ``1e-12`` of the largest, so a direction the record does not see gets a
huge but finite variance instead of a failed inverse.

Identifiability: a quantity is *identified* when its relative sigma, ``sigma_i / scale_i``,
is at most ``max_rel_sigma`` and no correlation with another fitted quantity reaches
``max_correlation`` in magnitude. The record's weakest combination is the right singular
vector of ``J_rel`` with the smallest singular value ``S_min``, named with its coefficients
on the relative changes ``dx_i / scale_i``; its relative sigma is ``s / S_min``. Each
quantity not identified is named with the poorly determined direction (relative sigma
``s / S_j`` over ``max_rel_sigma``) in which it has the largest coefficient.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["FitResult", "summarise"]

# relative singular values below this are treated as this (a finite, huge variance)
_SV_FLOOR = 1e-12
# coefficients under this in a named combination are left out of its text
_COEF_SHOWN = 0.05


@dataclasses.dataclass
class FitResult:
    """What :func:`~jaximplode.workflows.fit.fit` returns (SI units; the offset in s).

    - `names`: the fitted quantities (``Params`` keys, then ``"offset"`` if fitted).
    - `estimate`, `sigma`, `start`: per name; `relative_sigma`: sigma over the quantity's
      scale (see the module docstring); `bounds`: ``(lo, hi)`` per name.
    - `covariance` ``(k, k)``, `correlation` ``(k, k)``: in the order of `names`.
    - `identified`: per name; `weakest`: the record's least-determined combination
      (``coefficients`` per name, ``relative_sigma``, ``text``); `not_identified`: per
      unidentified name, why and the combination it belongs to.
    - `t`, `p`, `model`, `residual` (Pa): the record, the fitted model at its times and
      ``model - p``; `noise` (Pa): the weight ``w``; `noise_estimate` (Pa): ``s w``.
    - `path`: the accepted iterates (``step``, ``wall_s``, ``cost`` = half the weighted
      sum of squares, ``x`` per name); `n_steps`: solver steps (accepted or not);
      `converged`: the solver's tolerances met within its step limit; `wall_s` (s).
    """

    names: tuple
    estimate: dict
    sigma: dict
    relative_sigma: dict
    start: dict
    bounds: dict
    covariance: np.ndarray
    correlation: np.ndarray
    identified: dict
    weakest: dict
    not_identified: dict
    t: np.ndarray
    p: np.ndarray
    model: np.ndarray
    residual: np.ndarray
    noise: float
    noise_estimate: float
    path: list
    n_steps: int
    converged: bool
    wall_s: float
    rise: bool
    sensor: str

    def to_json(self) -> dict:
        """A JSON-ready summary (no record arrays): estimates, sigmas, covariance,
        correlation, identifiability, iterations and wall time."""
        return {
            "names": list(self.names),
            "estimate": self.estimate,
            "sigma": self.sigma,
            "relative_sigma": self.relative_sigma,
            "start": self.start,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "covariance": self.covariance.tolist(),
            "correlation": self.correlation.tolist(),
            "identified": self.identified,
            "not_identified": self.not_identified,
            "weakest_combination": self.weakest,
            "rise": self.rise,
            "sensor": self.sensor,
            "n_samples": int(self.t.size),
            "noise_weight_Pa": self.noise,
            "noise_estimate_Pa": self.noise_estimate,
            "rms_residual_Pa": float(np.sqrt(np.mean(self.residual**2))),
            "n_steps": self.n_steps,
            "n_accepted": len(self.path),
            "converged": self.converged,
            "wall_time_s": self.wall_s,
            "path": self.path,
        }


def _combination_text(names, v) -> str:
    parts = [f"{c:+.2f} d{n}" for n, c in zip(names, v, strict=True) if abs(c) >= _COEF_SHOWN]
    return " ".join(parts) + " (relative changes)"


def summarise(
    *,
    names,
    x,
    dxdu,
    J_u,
    r,
    noise,
    span,
    bounds,
    start,
    t,
    p,
    model,
    path,
    n_steps,
    converged,
    wall_s,
    rise,
    sensor,
    max_rel_sigma=0.1,
    max_correlation=0.99,
) -> FitResult:
    """The :class:`FitResult` of an estimate (see the module docstring). `x`, `dxdu`:
    ``(k,)`` the estimate and the transform's derivative there; `J_u` ``(n, k)`` and `r`
    ``(n,)``: the Jacobian and the weighted residuals there; `noise` (Pa): the weight;
    `span` (s): the record's length; the rest is passed through."""
    names = tuple(names)
    k = len(names)
    x = np.asarray(x, np.float64)
    r = np.asarray(r, np.float64)
    n = r.size
    J_x = np.asarray(J_u, np.float64) / np.asarray(dxdu, np.float64)[None, :]
    scale = np.abs(x)
    for i, nm in enumerate(names):
        if nm == "offset":
            scale[i] = max(scale[i], 0.01 * span)
        elif scale[i] == 0:
            scale[i] = abs(bounds[i][1] - bounds[i][0])
    J_rel = J_x * scale[None, :]
    s2 = float(r @ r) / max(n - k, 1)
    if np.all(np.isfinite(J_rel)) and np.any(J_rel):
        _, S, Vt = np.linalg.svd(J_rel, full_matrices=False)
        S = np.maximum(S, _SV_FLOOR * S[0])
    else:  # a non-finite Jacobian (an unphysical run at the estimate): nothing is known
        S, Vt = np.full(k, np.nan), np.eye(k)
    C_rel = s2 * (Vt.T / S**2) @ Vt
    C = C_rel * np.outer(scale, scale)
    sigma = np.sqrt(np.diag(C))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = C / np.outer(sigma, sigma)
    rel = sigma / scale
    v = Vt[-1] * np.sign(Vt[-1][np.argmax(np.abs(Vt[-1]))])
    weakest = {
        "coefficients": dict(zip(names, v.tolist(), strict=True)),
        "relative_sigma": float(np.sqrt(s2) / S[-1]),
        "text": _combination_text(names, v),
    }
    # the directions the record determines poorly; each unidentified quantity is named
    # with the one of them it weighs most in (the weakest if none is that poor)
    poor = [j for j in range(k) if np.sqrt(s2) / S[j] > max_rel_sigma] or [k - 1]
    identified, why = {}, {}
    for i, nm in enumerate(names):
        partners = [names[j] for j in range(k) if j != i and not abs(corr[i, j]) < max_correlation]
        ok = bool(rel[i] <= max_rel_sigma) and not partners
        identified[nm] = ok
        if not ok:
            reasons = []
            if not rel[i] <= max_rel_sigma:
                reasons.append(f"relative sigma {rel[i]:.3g} > {max_rel_sigma}")
            if partners:
                reasons.append(f"|correlation| >= {max_correlation} with {', '.join(partners)}")
            j = max(poor, key=lambda j: abs(Vt[j, i]))
            vj = Vt[j] * np.sign(Vt[j][np.argmax(np.abs(Vt[j]))])
            why[nm] = {
                "reason": "; ".join(reasons),
                "combination": _combination_text(names, vj),
                "combination_relative_sigma": float(np.sqrt(s2) / S[j]),
            }
    f = lambda a: dict(zip(names, np.asarray(a, np.float64).tolist(), strict=True))
    return FitResult(
        names=names,
        estimate=f(x),
        sigma=f(sigma),
        relative_sigma=f(rel),
        start=f(start),
        bounds=dict(zip(names, [tuple(b) for b in bounds], strict=True)),
        covariance=C,
        correlation=corr,
        identified=identified,
        weakest=weakest,
        not_identified=why,
        t=np.asarray(t),
        p=np.asarray(p),
        model=np.asarray(model),
        residual=np.asarray(model) - np.asarray(p),
        noise=float(noise),
        noise_estimate=float(np.sqrt(s2) * noise),
        path=path,
        n_steps=int(n_steps),
        converged=bool(converged),
        wall_s=float(wall_s),
        rise=bool(rise),
        sensor=sensor,
    )
