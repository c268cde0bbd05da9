"""Checkpoint and resume of the coupled implosion run, and its determinism, at the coarse
free-field set-up of the design-gradient tests (float64; ``jaximplode.checkpoint``).

A run interrupted after two blocks (a Ctrl-C inside the third, simulated by making the
driver's block raise ``KeyboardInterrupt``) and resumed from its checkpoint gives every
history, snapshot and shell array of the uninterrupted run bit for bit; the resumed run
redoes the predictor and the checkpoint's stored predictor pressure must match it. The
same run twice in one process is bit-identical too (one compiled program, run twice: the
CPU's threaded execution does not reorder its sums). Measured: 42 steps to 30 us (no
collapse yet: the loading phase), 1249 s for the whole test on the 2-core machine under a
load of about 15 (the coupled block's compile alone took 4 minutes).
"""

import numpy as np
import pytest

from jaximplode.cases import implosion_kind as IK
from jaximplode.checkpoint import RunCheckpoint
from jaximplode.config import dump_case
from jaximplode.integrate import driver as D

from .helpers import COARSE_FREE_FIELD, implosion_case

SETS = (*COARSE_FREE_FIELD, "run.t_end=3e-5", "run.snapshots=2", "numerics.block_steps=5")
WALL = ("wall_time_total_s", "predictor_wall_time_s", "coupled_wall_time_s")


def _flat(out):
    """Every array of a RunOutput, by name (the wall times left out)."""
    items = {"time": out.time}
    for name, (pos, p) in out.sensors.items():
        items[f"sensors/{name}"] = p
        items[f"sensors/{name}/position"] = np.asarray(pos)
    for group in ("energy", "totals", "shell"):
        for k, v in (getattr(out, group) or {}).items():
            items[f"{group}/{k}"] = v
    for k, v in out.fields.items():
        for kk, vv in v.items() if isinstance(v, dict) else [("", v)]:
            items[f"fields/{k}/{kk}"] = vv
    for k, v in out.summary.items():
        if k not in WALL:
            items[f"summary/{k}"] = v
    return items


def _assert_same(a, b):
    fa, fb = _flat(a), _flat(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        np.testing.assert_array_equal(np.asarray(fa[k]), np.asarray(fb[k]), err_msg=k)


@pytest.mark.slow  # three coarse coupled runs and their predictors: minutes on two cores
def test_resumed_coupled_run_is_bit_identical_and_the_run_is_deterministic(tmp_path, monkeypatch):
    case = implosion_case("free-field", *SETS)
    ref = IK.run(case, dtype="float64")
    n_ref = int(ref.summary["steps"]) if "steps" in ref.summary else len(ref.time) - 1
    print(f"\ncoupled: {n_ref} steps, status {ref.status}")
    assert ref.status in ("done", "no-collapse") and n_ref > 10

    sink = RunCheckpoint(
        tmp_path / "checkpoint.h5", case_toml=dump_case(case), dtype="float64", every_steps=5
    )
    block, calls = D._block, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return block(*args)

    monkeypatch.setattr(D, "_block", interrupted)
    with pytest.raises(KeyboardInterrupt) as e:
        IK.run(case, dtype="float64", checkpoint=sink)
    monkeypatch.setattr(D, "_block", block)
    part = e.value.args[0]
    assert part.status == "interrupted" and 1 < len(part.time) < len(ref.time)
    assert sink.written >= 2 and sink.failed == 0
    assert "hold_pressure" in sink.meta

    again = RunCheckpoint(sink.path, case_toml=dump_case(case), dtype="float64")
    resumed = IK.run(case, dtype="float64", checkpoint=again, resume=True)
    _assert_same(ref, resumed)
    _assert_same(ref, IK.run(case, dtype="float64"))
