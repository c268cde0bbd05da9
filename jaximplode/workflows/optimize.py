"""Constrained design optimisation over chosen ``Params`` leaves: :func:`optimize`.

The model is any *design problem*: an object with ``nominal_params`` (a pytree, usually
:class:`~jaximplode.params.Params`), ``quantity_names`` and a traced
``quantities(params, names)`` returning ``{name: scalar}`` (SI units), as the problems of
:mod:`jaximplode.workflows.optimize_problems` do (the wall's mass per length, its inner
diameter, the elastic ring's buckling pressure, the shell predictor's collapse pressure,
the coupled run's pulse features). The problem::

    minimise f(x)   subject to   q_j(x) <= b_j  or  q_j(x) >= b_j,   lo <= x <= hi,

``x`` the chosen leaves. Each leaf lives between its bounds by the scaled logistic
transform ``x = lo + (hi - lo) sigmoid(u)`` (as :mod:`~jaximplode.workflows.fit`), so the
optimiser works on an unbounded ``u`` of order one. The objective is scaled by its value at
the start, ``F = f / |f(x0)|``, and each constraint by its bound into ``g_j <= 0``,
``g_j = (q_j - b_j) / |b_j|`` (``<=``) or ``(b_j - q_j) / |b_j|`` (``>=``).

**Augmented Lagrangian** (Powell-Hestenes-Rockafellar for inequalities; Rockafellar 1973;
Nocedal & Wright 2006, *Numerical Optimization*, §17.4; Conn, Gould & Toint 1991 for the
penalty update)::

    L_A(u; lam, mu) = F + (1 / 2 mu) sum_j [max(0, lam_j + mu g_j)^2 - lam_j^2].

Each outer iteration takes `inner_steps` Adam steps (Kingma & Ba 2015, ``optax.adam``) on
``L_A`` in ``u``, then updates the multipliers ``lam_j <- max(0, lam_j + mu g_j)``; the
penalty grows, ``mu <- penalty_growth mu``, whenever the largest violation has not fallen
to a quarter of the previous outer iteration's. The gradients are forward mode: one
``jax.jacfwd`` of the quantities in ``u`` gives all of them at once (one primal run and one
tangent per leaf).

**Convergence** (tested after each outer iteration, at its last iterate, with the updated
multipliers): feasibility ``max_j max(g_j, 0) <= feasibility_tol``; stationarity
``|| dF/du + sum_j lam_j dg_j/du ||_inf <= stationarity_tol`` (the gradient of the
Lagrangian in the transformed ``u``: a leaf held at a bound has ``dx/du -> 0``, so this is
the bounded problem's projected KKT condition); complementarity
``max_j lam_j |g_j| <= feasibility_tol``. Otherwise it stops after `max_outer` outer
iterations, unconverged (``converged`` False).
"""

from __future__ import annotations

import dataclasses
import math
import re
import time

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from ._common import check_keys, get_leaf, with_leaves

__all__ = ["Constraint", "OptimizeResult", "optimize", "parse_constraint"]

# the optimiser's settings, recorded with its result
_SETTINGS = (
    "learning_rate",
    "inner_steps",
    "max_outer",
    "penalty",
    "penalty_growth",
    "max_penalty",
    "lr_floor",
    "stationarity_tol",
    "feasibility_tol",
)
_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=)\s*(\S+)\s*$")


@dataclasses.dataclass(frozen=True)
class Constraint:
    """``quantity sense bound``: `quantity` a name of the problem's ``quantity_names``,
    `sense` ``"<="`` or ``">="``, `bound` in the quantity's SI unit (nonzero: it is the
    constraint's scale)."""

    quantity: str
    sense: str
    bound: float

    def __post_init__(self):
        if self.sense not in ("<=", ">="):
            raise InputError("constraint", self.sense, '"<=" or ">="')
        if not (math.isfinite(self.bound) and self.bound != 0):
            raise InputError(f"constraint {self.quantity}", self.bound, "a finite, nonzero bound")

    def __str__(self) -> str:
        return f"{self.quantity}{self.sense}{self.bound:g}"


def parse_constraint(text) -> Constraint:
    """A :class:`Constraint` of ``"NAME<=VALUE"`` or ``"NAME>=VALUE"`` (or one as it is)."""
    if isinstance(text, Constraint):
        return text
    m = _CONSTRAINT.match(str(text))
    if not m:
        raise InputError("--constraint", text, "NAME<=VALUE or NAME>=VALUE, VALUE in SI units")
    try:
        bound = float(m.group(3))
    except ValueError:
        raise InputError("--constraint", text, "a number after <= or >=") from None
    return Constraint(m.group(1), m.group(2), bound)


@dataclasses.dataclass
class OptimizeResult:
    """What :func:`optimize` returns.

    **Fields:** `names` the leaves; `x` ``{name: value}`` the last iterate (SI units);
    `objective` (its name) and `objective_value`; `constraints` the :class:`Constraint`\\ s
    and `constraint_values` ``{str(c): value}``; `multipliers` ``{str(c): lam}``; `bounds`
    ``{name: (lo, hi)}``; `start` ``{name: x0}``; `history` one dict per Adam step
    (``iteration``, ``outer``, ``x``, ``objective``, ``quantities``, ``merit``,
    ``stationarity``, ``feasibility``, ``mu``, ``wall_s``); `outer` one dict per outer
    iteration (the convergence test's numbers); `converged`, `reason`; `n_evaluations`
    (runs of the model with its Jacobian); `wall_s` (s, including the compile).
    """

    names: tuple
    x: dict
    objective: str
    objective_value: float
    constraints: tuple
    constraint_values: dict
    multipliers: dict
    bounds: dict
    start: dict
    history: list
    outer: list
    converged: bool
    reason: str
    n_evaluations: int
    wall_s: float
    settings: dict

    def feasible(self, tol: float | None = None) -> bool:
        """True if every constraint holds at `x` within `tol` (relative to its bound;
        default the run's feasibility tolerance)."""
        tol = self.settings["feasibility_tol"] if tol is None else tol
        return all(_g(c, self.constraint_values[str(c)]) <= tol for c in self.constraints)

    def to_json(self) -> dict:
        """A JSON-ready dict: the optimum, the constraints against their limits, the
        convergence test and the whole history."""
        return {
            "converged": self.converged,
            "reason": self.reason,
            "params": list(self.names),
            "optimum": self.x,
            "objective": {"name": self.objective, "value": self.objective_value},
            "constraints": [
                {
                    "quantity": c.quantity,
                    "sense": c.sense,
                    "bound": c.bound,
                    "value": self.constraint_values[str(c)],
                    "multiplier": self.multipliers[str(c)],
                    "satisfied": _g(c, self.constraint_values[str(c)])
                    <= self.settings["feasibility_tol"],
                }
                for c in self.constraints
            ],
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "start": self.start,
            "settings": self.settings,
            "n_evaluations": self.n_evaluations,
            "wall_time_s": self.wall_s,
            "outer_iterations": self.outer,
            "history": self.history,
        }


def _g(c: Constraint, q: float) -> float:
    """The scaled constraint, <= 0 where it holds."""
    d = (q - c.bound) if c.sense == "<=" else (c.bound - q)
    return d / abs(c.bound)


def _bounds_of(names, start, bounds):
    lo, hi = [], []
    for k in names:
        x0 = start[k]
        if k in bounds:
            b = tuple(float(v) for v in bounds[k])
        elif x0 > 0:
            b = (0.5 * x0, 2.0 * x0)
        else:
            raise InputError(f"bounds[{k!r}]", None, "bounds (lo, hi) for a leaf not > 0")
        if not (len(b) == 2 and all(math.isfinite(v) for v in b) and b[0] < b[1]):
            raise InputError(f"bounds[{k!r}]", b, "(lo, hi), finite, lo < hi")
        if not b[0] < x0 < b[1]:
            raise InputError(f"x0[{k!r}]", x0, f"strictly inside its bounds {b}")
        lo.append(b[0])
        hi.append(b[1])
    return np.asarray(lo), np.asarray(hi)


def _check_settings(settings: dict) -> None:
    for name in ("learning_rate", "penalty", "max_penalty", "stationarity_tol", "feasibility_tol"):
        v = settings[name]
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise InputError(name, v, "> 0")
    if not settings["penalty_growth"] >= 1:
        raise InputError("penalty_growth", settings["penalty_growth"], ">= 1")
    if not 0 < settings["lr_floor"] <= 1:
        raise InputError("lr_floor", settings["lr_floor"], "in (0, 1]")
    for name in ("inner_steps", "max_outer"):
        v = settings[name]
        if not (isinstance(v, int) and v >= 1):
            raise InputError(name, v, "an integer >= 1")


def optimize(
    problem,
    *,
    params,
    objective: str = "mass_per_length",
    constraints=(),
    bounds: dict | None = None,
    x0: dict | None = None,
    learning_rate: float = 0.05,
    inner_steps: int = 20,
    max_outer: int = 30,
    penalty: float = 10.0,
    penalty_growth: float = 4.0,
    max_penalty: float = 1e3,
    lr_floor: float = 1e-4,
    stationarity_tol: float = 2e-3,
    feasibility_tol: float = 1e-3,
    progress=None,
) -> OptimizeResult:
    """Minimise `objective` over the leaves `params` subject to `constraints` (see the
    module docstring for the method and the convergence test).

    **Arguments:**

    - `problem`: a design problem (:mod:`~jaximplode.workflows.optimize_problems`:
      :func:`~jaximplode.workflows.optimize_problems.design_problem` builds one from a case).
    - `params`: dotted keys of scalar leaves of ``problem.nominal_params``.
    - `objective`: a name of ``problem.quantity_names``, minimised.
    - `constraints`: :class:`Constraint` s or strings ``"NAME<=VALUE"``/``"NAME>=VALUE"``.
    - `bounds`: ``{key: (lo, hi)}`` in SI units; default half to twice the start.
    - `x0`: ``{key: start}``; default the nominal leaves.
    - `learning_rate`: Adam's step in the transformed ``u`` (order one per unit).
    - `inner_steps`, `max_outer`: Adam steps per outer iteration; the outer limit.
    - `penalty`, `penalty_growth`: the initial ``mu`` and its growth factor.
    - `stationarity_tol`, `feasibility_tol`: the convergence test's tolerances.
    - `progress`: ``None``, or a callable given each outer iteration's record.

    Returns an :class:`OptimizeResult`. Raises ``InputError`` for bad input, before any
    compile; a model that goes unphysical (a NaN quantity) stops the loop (``reason``).
    """
    import optax

    settings = {k: v for k, v in locals().items() if k in _SETTINGS}
    _check_settings(settings)
    keys = tuple(params)
    base = problem.nominal_params
    check_keys(base, keys)
    cons = tuple(parse_constraint(c) for c in constraints)
    offered = tuple(problem.quantity_names)
    for name, field in [(objective, "objective")] + [(c.quantity, "constraint") for c in cons]:
        if name not in offered:
            raise InputError(field, name, ", ".join(offered))
    if len({str(c) for c in cons}) != len(cons):
        raise InputError("constraints", [str(c) for c in cons], "distinct constraints")
    bounds, x0 = dict(bounds or {}), dict(x0 or {})
    for d, what in ((bounds, "bounds"), (x0, "x0")):
        for k in d:
            if k not in keys:
                raise InputError(what, k, "keys among " + ", ".join(keys))
    start = {k: float(get_leaf(base, k)) for k in keys} | {k: float(v) for k, v in x0.items()}
    lo, hi = _bounds_of(keys, start, bounds)
    xs = np.asarray([start[k] for k in keys])
    u = np.log((xs - lo) / (hi - xs))

    dt = jnp.asarray(get_leaf(base, keys[0])).dtype
    lo_j, hi_j = jnp.asarray(lo, dt), jnp.asarray(hi, dt)
    wanted = (objective,) + tuple(dict.fromkeys(c.quantity for c in cons))

    def values(v):
        x = lo_j + (hi_j - lo_j) * jax.nn.sigmoid(v)
        q = problem.quantities(with_leaves(base, keys, [x[i] for i in range(len(keys))]), wanted)
        out = jnp.stack([jnp.asarray(q[n], dt) for n in wanted])
        return out, out

    evaluate = jax.jit(jax.jacfwd(values, has_aux=True))
    idx = {n: i for i, n in enumerate(wanted)}
    t0 = time.perf_counter()
    n_eval = 0

    def at(v):
        nonlocal n_eval
        J, q = evaluate(jnp.asarray(v, dt))
        n_eval += 1
        return np.asarray(q, np.float64), np.asarray(J, np.float64)

    q, J = at(u)
    if not np.all(np.isfinite(q)):
        raise InputError("x0", start, "a start at which the model runs (its quantities are NaN)")
    f_scale = abs(q[0]) or 1.0

    def scaled(q, J):
        F, dF = q[0] / f_scale, J[0] / f_scale
        g = np.asarray([_g(c, q[idx[c.quantity]]) for c in cons])
        sgn = np.asarray([1.0 if c.sense == "<=" else -1.0 for c in cons])
        dg = np.asarray(
            [s * J[idx[c.quantity]] / abs(c.bound) for c, s in zip(cons, sgn, strict=True)]
        )
        return F, dF, g, dg.reshape(len(cons), len(keys))

    lam = np.zeros(len(cons))
    mu = float(penalty)
    history, outer = [], []
    converged, reason = False, "max_outer"
    last_violation = math.inf
    it = 0
    lr = float(learning_rate)
    for k in range(max_outer):
        # a fresh Adam per outer iteration (the merit function changes with lam and mu);
        # a step that raises the merit is undone and the step halved, so that the iterates
        # settle to within the tolerances; each outer iteration may double it back
        opt = optax.inject_hyperparams(optax.adam)(learning_rate=lr)
        state = opt.init(jnp.asarray(u))
        merit, grad, g = _merit(scaled(q, J), lam, mu)
        for _ in range(inner_steps):
            history.append(_record(it, k, keys, lo, hi, u, q, wanted, merit, grad, g, mu, t0))
            upd, state_new = opt.update(jnp.asarray(grad), state)
            u_new = np.asarray(optax.apply_updates(jnp.asarray(u), upd), np.float64)
            q_new, J_new = at(u_new)
            it += 1
            if not np.all(np.isfinite(q_new)):
                q = q_new
                break
            m_new, g_new, gg_new = _merit(scaled(q_new, J_new), lam, mu)
            if m_new > merit and lr > learning_rate * lr_floor:
                lr *= 0.5
                state = _with_rate(opt, opt.init(jnp.asarray(u)), lr)
                continue
            u, q, J, state = u_new, q_new, J_new, state_new
            merit, grad, g = m_new, g_new, gg_new
            if lr < learning_rate:
                lr = min(1.5 * lr, float(learning_rate))
                state = _with_rate(opt, state, lr)
        if not np.all(np.isfinite(q)):
            reason = "unphysical"
            break
        F, dF, g, dg = scaled(q, J)
        lam = np.maximum(0.0, lam + mu * g)
        violation = float(np.max(np.maximum(g, 0.0), initial=0.0))
        stationarity = float(np.max(np.abs(dF + lam @ dg)))
        complementarity = float(np.max(lam * np.abs(g), initial=0.0))
        rec = {
            "outer": k,
            "iteration": it,
            "x": dict(zip(keys, _x(lo, hi, u).tolist(), strict=True)),
            "objective": float(q[0]),
            "feasibility": violation,
            "stationarity": stationarity,
            "complementarity": complementarity,
            "multipliers": {str(c): float(v) for c, v in zip(cons, lam, strict=True)},
            "mu": mu,
            "wall_s": time.perf_counter() - t0,
        }
        outer.append(rec)
        if progress is not None:
            progress(rec)
        if (
            violation <= feasibility_tol
            and stationarity <= stationarity_tol
            and complementarity <= feasibility_tol
        ):
            converged, reason = True, "kkt"
            break
        if violation > max(0.25 * last_violation, feasibility_tol):
            mu = min(mu * penalty_growth, max_penalty)
        last_violation = violation
    F, dF, g, dg = scaled(q, J)
    grad = dF + np.maximum(0.0, lam + mu * g) @ dg
    history.append(_record(it, len(outer), keys, lo, hi, u, q, wanted, math.nan, grad, g, mu, t0))
    return OptimizeResult(
        names=keys,
        x=dict(zip(keys, _x(lo, hi, u).tolist(), strict=True)),
        objective=objective,
        objective_value=float(q[0]),
        constraints=cons,
        constraint_values={str(c): float(q[idx[c.quantity]]) for c in cons},
        multipliers={str(c): float(v) for c, v in zip(cons, lam, strict=True)},
        bounds={k: (float(a), float(b)) for k, a, b in zip(keys, lo, hi, strict=True)},
        start=start,
        history=history,
        outer=outer,
        converged=converged,
        reason=reason,
        n_evaluations=n_eval,
        wall_s=time.perf_counter() - t0,
        settings=settings,
    )


def _with_rate(opt, state, lr):
    """`state` of ``inject_hyperparams(adam)`` `opt` with its learning rate set to `lr`."""
    state.hyperparams["learning_rate"] = jnp.asarray(lr)
    return state


def _merit(scaled, lam, mu):
    """The augmented Lagrangian, its gradient in ``u`` and the scaled constraints."""
    F, dF, g, dg = scaled
    shifted = np.maximum(0.0, lam + mu * g)
    return F + float(np.sum(shifted**2 - lam**2)) / (2 * mu), dF + shifted @ dg, g


def _x(lo, hi, u):
    return lo + (hi - lo) / (1.0 + np.exp(-np.asarray(u)))


def _record(it, k, keys, lo, hi, u, q, wanted, merit, grad, g, mu, t0) -> dict:
    return {
        "iteration": it,
        "outer": k,
        "x": dict(zip(keys, _x(lo, hi, u).tolist(), strict=True)),
        "objective": float(q[0]),
        "quantities": dict(zip(wanted, q.tolist(), strict=True)),
        "merit": float(merit),
        "stationarity": float(np.max(np.abs(grad))),
        "feasibility": float(np.max(np.maximum(g, 0.0), initial=0.0)),
        "mu": float(mu),
        "wall_s": time.perf_counter() - t0,
    }
