"""A finished run's ``results.h5`` read back as a :class:`~jaximplode.output.RunOutput` and
its resolved case, to draw its plots again (host side)."""

from __future__ import annotations

import tomllib

import numpy as np

from ..io import read_results
from ..output import RunOutput


def read_output(path) -> tuple[RunOutput, dict | None]:
    """``(RunOutput, case)`` of the results file `path` (the case None where the file's
    ``case`` attribute is missing or not TOML)."""
    d = read_results(path)
    attrs = d.get("attrs", {})
    try:
        case = tomllib.loads(attrs.get("case", ""))
    except tomllib.TOMLDecodeError:
        case = None
    sensors = {
        name: (tuple(np.atleast_1d(s.get("position", ())).tolist()), np.asarray(s["pressure"]))
        for name, s in (d.get("sensors") or {}).items()
    }
    summary = {
        k: (v.item() if isinstance(v, np.generic) else v) for k, v in d.get("summary", {}).items()
    }
    out = RunOutput(
        status=str(attrs.get("status", "done")),
        time=np.asarray(d.get("time", np.zeros(0))),
        sensors=sensors,
        energy=d.get("energy") or {},
        totals=d.get("totals") or {},
        fields=d.get("fields") or {},
        shell=d.get("shell"),
        summary=summary,
        diagnosis=summary.get("diagnosis"),
    )
    return out, case
