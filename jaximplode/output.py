"""Host-side container for what a run produced (numpy only, never traced).

This is the contract between the physics drivers (``jaximplode.cases``) and the host faces
(``jaximplode.io``, ``jaximplode.plot``, ``jaximplode.cli``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

# The files a run writes into its output folder (what `jaximplode run --overwrite` replaces):
# the results, the resolved case, the plots of jaximplode.plot and the ParaView files of
# jaximplode.paraview.
RESULT_FILES = (
    "results.h5",
    "case.toml",
    "pressure.png",
    "energy.png",
    "fields.png",
    "implosion.png",
    "animation.gif",
    "fields.xdmf",
    "shell.xdmf",
    "paraview.h5",
)


@dataclasses.dataclass
class RunOutput:
    """Everything a run writes to ``results.h5``.

    **Fields:**

    - `status`: ``"done"``, ``"unphysical"``, ``"max-steps"``, ``"stalled"`` (a time step
      that no longer advances the time), ``"interrupted"`` or ``"no-collapse"``.
    - `time`: sample times of the histories, shape ``(nt,)`` (s).
    - `sensors`: ``name -> (position (m) as a tuple, pressure history (nt,) in Pa)``.
    - `energy`: ``name -> history (nt,)`` in J (``fluid_kinetic``, ``shell_strain``, ...).
    - `totals`: ``name -> history (nt,)``: conserved totals (``mass_<material>`` in kg,
      ``momentum_<axis>`` in kg m/s, ``energy`` in J).
    - `fields`: snapshots: ``"time"`` (ns,) s; ``"coords"``: ``axis -> cell centres (m)``;
      ``"density"``, ``"pressure"``: ``(ns, *grid)``; ``"velocity"``: ``(ns, *grid, ndim)``;
      ``"volume_fraction"``: ``material -> (ns, *grid)``.
    - `shell`: optional ``name -> array`` (node positions at snapshot times, thickness).
    - `summary`: scalar results (``peak_pressure_<sensor>``, ``peak_fluid_speed``, ...).
    - `diagnosis`: why a run stopped early, or ``None``.
    - `plots`: names of the plots the case wants (see ``jaximplode.plot``).
    """

    status: str
    time: np.ndarray
    sensors: dict = dataclasses.field(default_factory=dict)
    energy: dict = dataclasses.field(default_factory=dict)
    totals: dict = dataclasses.field(default_factory=dict)
    fields: dict = dataclasses.field(default_factory=dict)
    shell: dict | None = None
    summary: dict = dataclasses.field(default_factory=dict)
    diagnosis: str | None = None
    plots: tuple = ("sensors", "energy", "fields")
