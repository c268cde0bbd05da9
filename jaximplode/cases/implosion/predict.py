"""The structure-only collapse-pressure predictor of an ``implosion`` case and the
calibration of its wall thickness to a target collapse pressure (host side).

The predictor (``solver.method``: by default the static path following of
:func:`jaximplode.shell.predict_collapse_static`, the same as ``jaximplode collapse``)
loads the tube quasi-statically and returns its collapse pressure ``p_c`` (the first loss
of stability under pressure control) and the equilibrium there: the collapse pressure
comes out of the shell's physics, never out of the case file. The calibration
(``calibration.target_collapse_pressure > 0``) fits the wall thickness so that the
predictor collapses at that pressure.
"""

from __future__ import annotations

import copy
import math

from ...errors import UnphysicalError
from .. import shell_cases as SC
from ..shell_cases import x64_context


def predict_shown(case, progress, *, desc="predictor"):
    """:func:`predict` with its loop (the static path's increments, the dynamic ramp's
    chunks) counted on `progress` (a :class:`~jaximplode.progress.Progress`; disabled, the
    plain :func:`predict`)."""
    if not progress.enabled:
        return predict(case)
    with progress.counter(desc, **SC.counted(case)) as tick:
        return predict(case, log=tick)


def predict(case, *, method=None, log=None):
    """The structure-only collapse prediction of the case's tube: a
    :class:`~jaximplode.shell.CollapseResult` (positions in the shell's own frame).

    `method` (default ``solver.method``): ``static``, the volume-controlled path following
    of :func:`~jaximplode.shell.predict_collapse_static` stopped at the first loss of
    stability (the coupled run then does the collapse, so no dynamic continuation), the same
    collapse pressure as ``jaximplode collapse``; or ``dynamic``, the relaxation ramp of
    :func:`~jaximplode.shell.predict_collapse` (a fixed number of steps, which the
    design-gradient path differentiates). `log` as for
    :func:`~jaximplode.shell.predict_collapse_static` and
    :func:`~jaximplode.shell.predict_collapse`."""
    from ...shell.collapse import predict_collapse
    from ...shell.static import StaticSettings, predict_collapse_static

    method = method or case["solver"].get("method", "static")
    with x64_context(case):
        model = SC.build_model(case, contact=False)
        if method == "static":
            return predict_collapse_static(
                model,
                linear=False,
                ramp=SC.ramp_options(case),
                settings=StaticSettings(continue_dynamic=False),
                log=log,
            )
        return predict_collapse(
            model,
            ramp=SC.ramp_options(case),
            max_ramps=case["solver"]["max_ramps"],
            linear=False,
            log=log,
        )


def calibrate(case, *, log=None, progress=None):
    """Fit ``tube.thickness`` (outer diameter kept) so that the predictor collapses at
    ``calibration.target_collapse_pressure`` (Pa, overpressure): secant steps on
    ``ln p_c(ln t)``, started from the one-sided slope of two predictor runs
    ``calibration.slope_step`` (relative thickness step) apart. A secant and not the
    predictor's own derivative because the specimen's collapse is a loss of stability
    located by bisection, where the static path has no smooth maximum to differentiate.
    `log` is given a line per step; `progress` (a :class:`~jaximplode.progress.Progress`,
    or None) shows each predictor run's increments.
    Returns ``(thickness (m), list of (thickness, p_c, d ln p_c / d ln t))``."""
    from ...progress import Progress

    progress = progress or Progress(False)
    cal = case["calibration"]
    target = float(cal["target_collapse_pressure"])
    tol = float(cal["tolerance"])
    c = copy.deepcopy(case)
    hist = []

    def p_of(t):
        c["tube"]["thickness"] = t
        desc = f"calibration predictor (t = {t * 1e3:.5f} mm)"
        return float(predict_shown(c, progress, desc=desc).collapse_pressure)

    t = float(case["tube"]["thickness"])
    p = p_of(t)
    slope = None
    for _ in range(int(cal["max_iterations"])):
        if slope is None:
            t2 = t * (1.0 + float(cal["slope_step"]))
            slope = math.log(p_of(t2) / p) / math.log(t2 / t)
        hist.append((t, p, slope))
        if log:
            log(
                f"calibration: t = {t * 1e3:.5f} mm -> p_c = {p / 1e6:.4f} MPa "
                f"(d ln p / d ln t = {slope:.3f})"
            )
        if abs(p / target - 1.0) < tol:
            return t, hist
        if not slope > 0.5:
            raise UnphysicalError(
                f"calibration: d ln p_c / d ln t = {slope:.3g} at t = {t} m is not above 0.5; "
                "the collapse pressure does not respond to the thickness"
            )
        t_new = t * (target / p) ** (1.0 / slope)
        p_new = p_of(t_new)
        slope = math.log(p_new / p) / math.log(t_new / t)
        t, p = t_new, p_new
    hist.append((t, p, slope))
    if abs(p / target - 1.0) >= tol and log:
        log(f"calibration: not converged in {cal['max_iterations']} steps, p_c = {p / 1e6:.4f} MPa")
    return t, hist
