"""The design problems of :func:`jaximplode.workflows.optimize.optimize`: traced quantities
of a case's :class:`~jaximplode.params.Params`.

Each problem has ``nominal_params``, ``quantity_names`` and ``quantities(params, names)``
(traced; ``{name: scalar}`` in SI units). Quantities, cheapest first:

- ``mass_per_length`` (kg/m): the wall's ``rho pi t (D - t)``, ``D`` the outer diameter,
  ``t`` the wall (the annulus between ``D`` and ``D - 2t``).
- ``inner_diameter`` (m): ``D - 2t``, the bore a payload needs.
- ``ring_buckling_pressure`` (Pa): the elastic plane-strain ring's
  ``E t^3 / (4 R^3 (1 - nu^2))`` (:func:`~jaximplode.shell.buckling.ring_buckling_pressure`,
  ``R = (D - t) / 2``): analytic, for long tubes, an upper bound of the collapse of an
  imperfect or yielding one.
- ``collapse_pressure`` (Pa, overpressure over the air inside): the shell predictor's
  dynamic, volume-controlled relaxation ramp (:func:`~jaximplode.shell.peak_pressure`:
  the largest load over a fixed number of damped explicit steps), traced and
  differentiable almost everywhere (forward mode through the scan; the derivative of the
  peak sample's pressure). It is the coupled run's start in
  :class:`~jaximplode.ImplosionDesign`. The case's default ``static`` predictor (Newton
  path following, :func:`~jaximplode.shell.static.predict_collapse_static`) is a host loop
  that neither ``vmap`` nor ``jacfwd`` can enter, so it is not used here; its collapse
  pressure is a few per cent below the ramp's (the ramp overshoots a slow bifurcation).
  The ramp's settings are the nominal design's, held fixed (static shapes), with its time
  step the smallest stable step over the corners of the leaves' bounds and its length
  `step_margin` times the nominal host predictor's steps, so that a design up to about
  that much stronger still collapses within the run.
- ``spike``, ``trough``, ``water_hammer`` and their ``*_smooth`` (log-sum-exp) and
  ``*_rise`` forms, ``impulse`` (Pa, Pa s): the coupled run's pulse features at one sensor
  (:meth:`jaximplode.ImplosionDesign.pulse` in the windows of a nominal run,
  :mod:`jaximplode.analysis.measures`). Each evaluation is a coupled run: minutes to
  compile, slow to run; inside an optimiser that takes large steps the smooth forms are
  the right choice (see :mod:`jaximplode.analysis.measures`).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from ..errors import InputError

__all__ = ["GEOMETRIC", "SHELL", "PULSE", "ShellProblem", "PulseProblem", "design_problem"]

GEOMETRIC = ("mass_per_length", "inner_diameter", "ring_buckling_pressure")
SHELL = GEOMETRIC + ("collapse_pressure",)
PULSE = tuple(
    f"{f}{s}" for f in ("spike", "trough", "water_hammer") for s in ("", "_smooth", "_rise")
) + ("impulse", "positive_impulse")


def geometric(params, name: str):
    """A quantity of :data:`GEOMETRIC` of `params` (traced)."""
    tb, m = params.tube, params.material
    D, t = tb.outer_diameter, tb.thickness
    if name == "mass_per_length":
        return m.rho * jnp.pi * t * (D - t)
    if name == "inner_diameter":
        return D - 2.0 * t
    if name == "ring_buckling_pressure":
        R = 0.5 * (D - t)
        return m.E * t**3 / (4.0 * R**3 * (1.0 - m.nu**2))
    raise InputError("quantity", name, ", ".join(GEOMETRIC))


def _corners(params, keys, bounds):
    """`params` at each corner of the leaves' `bounds` (at most 2^3 of them, else the
    lower and upper corners)."""
    from ._common import with_leaves

    keys = [k for k in keys if k in bounds]
    if not keys:
        return [params]
    if len(keys) > 3:
        return [with_leaves(params, keys, [bounds[k][i] for k in keys]) for i in (0, 1)]
    out = []
    for j in range(2 ** len(keys)):
        out.append(with_leaves(params, keys, [bounds[k][(j >> b) & 1] for b, k in enumerate(keys)]))
    return out


class ShellProblem:
    """The :data:`SHELL` quantities of an ``implosion`` case's tube (the shell alone).

    `case` a validated case dict; `dtype` ``"float64"`` (x64 on) or ``"float32"``;
    `bounds` ``{key: (lo, hi)}`` of the leaves to be varied (for the ramp's time step);
    `step_margin` (>= 1) the ramp's length over the nominal predictor's steps. Host-side
    set-up: one nominal dynamic predictor run (as ``jaximplode collapse`` with
    ``solver.method = "dynamic"``), only if ``collapse_pressure`` is wanted."""

    quantity_names = SHELL

    def __init__(self, case, *, dtype="float64", bounds=None, step_margin=1.6, need_ramp=True):
        import jax

        from ..builders import shell_model
        from ..discretisation import Discretisation
        from ..params import Params

        if dtype not in ("float32", "float64"):
            raise InputError("dtype", dtype, '"float32" or "float64"')
        if dtype == "float64" and not jax.config.jax_enable_x64:
            raise InputError("dtype", dtype, "float64 only with jax_enable_x64 set")
        if not step_margin >= 1:
            raise InputError("step_margin", step_margin, ">= 1")
        self.case = case
        self.dtype = dtype
        self.disc = Discretisation.from_case(case, dtype)
        self.nominal_params = Params.from_case(case).astype(dtype)
        self.ramp, self.n_ramp_steps = None, 0
        if need_ramp:
            import dataclasses

            from ..cases import implosion_kind as IK
            from ..cases import shell_cases as SC
            from ..shell.collapse import ramp_settings

            with SC.x64_context(case):
                pred = IK.predict(case, method="dynamic")
                model = SC.build_model(case, contact=False)
                rs = ramp_settings(model, **SC.ramp_options(case))
            # the thickest, stiffest corner has the smallest stable step
            dts = [
                float(shell_model(p, self.disc, contact=False).stable_dt(0.8))
                for p in _corners(self.nominal_params, tuple(bounds or ()), dict(bounds or {}))
            ]
            self.ramp = dataclasses.replace(rs, dt=min([rs.dt, *dts]))
            steps = int(pred.steps) * rs.dt / self.ramp.dt
            self.n_ramp_steps = math.ceil(step_margin * steps)

    def quantities(self, params, names) -> dict:
        """``{name: value}`` of `names` (traced)."""
        out = {}
        for n in names:
            if n == "collapse_pressure":
                if self.ramp is None:
                    raise InputError("quantity", n, "a problem built with its ramp")
                from ..builders import shell_model
                from ..shell.collapse import peak_pressure

                model = shell_model(params, self.disc, contact=False)
                out[n] = peak_pressure(model, self.ramp, self.n_ramp_steps)
            else:
                out[n] = geometric(params, n)
        return out


class PulseProblem:
    """The :data:`SHELL` quantities and the pulse features (:data:`PULSE`) at `sensor` of
    an :class:`~jaximplode.ImplosionDesign` `design`; `windows` from its
    :meth:`~jaximplode.ImplosionDesign.nominal_pulse` (run here if not given)."""

    quantity_names = SHELL + PULSE

    def __init__(self, design, *, sensor=None, windows=None):
        self.design = design
        self.nominal_params = design.nominal_params
        if windows is None:
            windows = design.nominal_pulse(sensor)[1]
        self.windows = windows

    def quantities(self, params, names) -> dict:
        """``{name: value}`` of `names` (traced; one coupled run for any pulse feature)."""
        out = {}
        if any(n in PULSE for n in names):
            m = self.design.pulse(params, self.windows)
            out |= {n: getattr(m, n) for n in names if n in PULSE}
        if "collapse_pressure" in names:
            out["collapse_pressure"] = self.design.collapse_pressure(params)
        for n in names:
            if n in GEOMETRIC:
                out[n] = geometric(params, n)
        return out


def design_problem(case, names, *, sets=(), dtype="float64", bounds=None, sensor=None, **options):
    """The cheapest problem that offers the quantities `names` of `case` (a built-in name,
    TOML path or dict, `sets` applied): a :class:`ShellProblem` unless a pulse feature is
    wanted, then a :class:`PulseProblem` of an ``ImplosionDesign`` (`options` go to it).
    Raises ``InputError`` for an unknown quantity, before any compile."""
    from ._common import implosion_case

    names = tuple(names)
    for n in names:
        if n not in SHELL + PULSE:
            raise InputError("quantity", n, ", ".join(SHELL + PULSE))
    c = implosion_case(case, sets, purpose="optimize designs the implosion's tube")
    if any(n in PULSE for n in names):
        from ..cases import implosion_kind as IK
        from ..design import ImplosionDesign

        table = tuple(IK.sensor_table(c))
        if sensor is not None and sensor not in table:
            raise InputError("sensor", sensor, ", ".join(table))
        return PulseProblem(ImplosionDesign(c, dtype=dtype, **options), sensor=sensor)
    return ShellProblem(
        c, dtype=dtype, bounds=bounds, need_ramp="collapse_pressure" in names, **options
    )
