"""Plots of a run (host side, matplotlib; never traced).

Figures are drawn on the Agg canvas through ``matplotlib.figure.Figure`` directly, so
nothing here touches pyplot's global state or the user's chosen backend. Each file is
written atomically (temporary file, then ``os.replace``).

Plot names a case may ask for in ``RunOutput.plots``:

- ``"sensors"`` → ``pressure.png`` (:mod:`.sensors`): each sensor's absolute pressure
  against time, the collapse onset, collapse spike, cavitation trough and first water-hammer
  peak of :func:`jaximplode.analysis.pulse_features` marked, and the validation experiment's
  measurement where the case is that experiment;
- ``"energy"`` → ``energy.png`` (:mod:`.energy`): the energy terms by plain name, the
  balance's residual in its own panel, and apart the diagnostics that are not conserved;
- ``"fields"`` → ``fields.png`` (:mod:`.fields`): pressure, speed and volume fraction at
  several times (2D maps at equal axis scales with the shell, the confinement and the
  sensors; 1D profiles overlaid).

With ``animate=True``, ``animation.gif`` (:mod:`.animation`): the pressure and the shell
over the saved snapshots. ``python -m jaximplode.plot RESULTS.h5`` draws them again from a
finished run's results file.
"""

from __future__ import annotations

import pathlib

from . import _common
from .animation import animation_frames, write_animation
from .energy import balance, energy_figure
from .fields import fields_figure
from .results import read_output
from .sensors import EXPERIMENT, Measurement, case_measurement, sensor_figure

__all__ = [
    "PLOTS",
    "EXPERIMENT",
    "Measurement",
    "animation_frames",
    "balance",
    "case_measurement",
    "energy_figure",
    "fields_figure",
    "make_plots",
    "read_output",
    "sensor_figure",
    "write_animation",
]

# plot name -> (file name, figure builder taking (out, case))
PLOTS = {
    "sensors": ("pressure.png", sensor_figure),
    "energy": ("energy.png", lambda out, case: energy_figure(out)),
    "fields": ("fields.png", fields_figure),
}
ANIMATION = "animation.gif"


def make_plots(out, outdir, *, case: dict | None = None, animate: bool = False):
    """Draw the plots ``out.plots`` asks for into ``outdir`` as PNG files.

    **Arguments:**

    - `out`: what the run produced (a :class:`~jaximplode.output.RunOutput`).
    - `outdir`: the folder to write into (created if needed).
    - `case`: the run's resolved case (its confinement is drawn, and its measurement
      overlaid); None reads ``outdir/case.toml`` where ``jaximplode run`` has written it.
    - `animate`: also write ``animation.gif``, one frame per snapshot.

    **Returns:** the paths written (a plot with nothing to show is skipped; names in
    ``out.plots`` that are not in ``PLOTS`` are skipped too).
    """
    outdir = pathlib.Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if case is None:
        case = _common.read_case(outdir)
    written = []
    for name in out.plots:
        if name not in PLOTS:
            continue
        filename, build = PLOTS[name]
        fig = build(out, case)
        if fig is not None:
            written.append(_common.save(fig, outdir / filename))
    if animate:
        path = write_animation(out, outdir / ANIMATION, case)
        if path is not None:
            written.append(path)
    return written
