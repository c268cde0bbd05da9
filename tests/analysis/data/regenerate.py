"""Regenerates ``experiment_coarse_sensor2.npz``, the coupled record of the CI pulse tests.

The coarse experiment of ``tests/analysis/test_pulse_gradients.py`` (``EXPERIMENT``: 4.5 mm
cells, a 16 x 9 shell, the confinement as stated) run by :class:`jaximplode.ImplosionDesign`
to 7 ms in float64; its valid steps, every fourth one, of ``t`` (s), sensor 2's pressure
``p`` (Pa, absolute) and the mid-section's ``r_min`` (m). About 10 to 20 minutes on the 2-core
CPU.

Usage, from the repository root: ``python -m tests.analysis.data.regenerate [OUT.npz]``
"""

from __future__ import annotations

import pathlib
import sys

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jaximplode import ImplosionDesign  # noqa: E402
from jaximplode.io import atomic_path  # noqa: E402

from ...coupling.helpers import implosion_case  # noqa: E402
from ..test_pulse_gradients import EXPERIMENT  # noqa: E402

OUT = pathlib.Path(__file__).with_name("experiment_coarse_sensor2.npz")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out = pathlib.Path(argv[0]) if argv else OUT
    P = ImplosionDesign(implosion_case("experiment", *EXPERIMENT), t_end=7e-3)
    h = jax.tree.map(np.asarray, jax.jit(P.trace)(P.nominal_params))
    v = h["valid"].astype(bool)
    j = P.sensor_index("sensor2")
    with atomic_path(out, suffix=".npz") as tmp:
        np.savez(
            tmp,
            t=h["t"][v][::4],
            p=h["sensors"][v][::4, j],
            r_min=h["r_min"][v][::4],
        )
    print(out)


if __name__ == "__main__":
    main()
