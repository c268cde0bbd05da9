"""``jaximplode.workflows.sweep``: batches of implosion cases as one ``jax.vmap``ped run.

- CI (no coupled compile): bad ``--vary`` input exits 2 naming the key, before the output
  folder is made (an unknown key, a value the case refuses, an empty list, a key that
  changes the static discretisation, a key the shared discretisation would ignore, zipped
  lists of unequal length); the memory plan's chunk size and its refusals; the CLI's files
  (CSV, JSON, HDF5, PNG) and exit status from the members' histories, with the batched run
  replaced by synthetic histories.
- slow (each compile of the coupled run is minutes on 2 cores): the vmapped sweep equals a
  loop of single-member runs (float64, relative 1e-10); chunked (the last chunk padded)
  equals unchunked; the CLI end to end; the predictor's start.
"""

import csv
import json
import math

import h5py
import numpy as np
import pytest

from jaximplode.cli import main
from jaximplode.errors import InputError
from jaximplode.workflows import sweep as S
from jaximplode.workflows.coarse import TINY_SWEEP

# a free-field specimen on a 22 x 89 grid, 16 x 9 shell nodes, 6 us (8 coupled steps)
TINY = TINY_SWEEP
TINY = (
    "grid.cell_size=0.0045",
    "mesh.n_theta=16",
    "mesh.n_z=9",
    "setup.domain_radius=0.1",
    "setup.domain_half_length=0.2",
    "grid.ratio=1.08",
    "coupling.shell_substeps=3",
    "shell_contact.enabled=false",
    "run.t_end=6e-6",
)
VARY = {"tube.thickness": [0.85e-3, 0.9e-3], "tube.length": [0.29, 0.302]}
HOLD = 3.0e6


def _sets():
    return [a for s in TINY for a in ("--set", s)]


def _cli(tmp_path, *extra):
    out = tmp_path / "sweep"
    argv = ["sweep", "free-field", *_sets(), "--hold-pressure", str(HOLD), "--out", str(out)]
    return main([*argv, *extra, "--quiet"]), out


@pytest.mark.parametrize(
    "args, field",
    [
        (["--vary", "tube.thicknes=1e-3,2e-3"], "tube.thicknes"),
        (["--vary", "tube.thickness=1e-3,-1e-3"], "tube.thickness"),
        (["--vary", "tube.thickness="], "--vary tube.thickness"),
        (["--vary", "mesh.n_theta=16,24"], "mesh.n_theta"),
        (["--vary", "grid.cell_size=0.0045,0.004"], "grid.cell_size"),
        (["--vary", "numerics.limiter=minmod,van-leer"], "numerics.limiter"),
        (["--zip", "--vary", "tube.thickness=1e-3,9e-4", "--vary", "tube.length=0.3"], "--zip"),
    ],
)
def test_bad_vary_exits_2_naming_the_key(tmp_path, capsys, args, field):
    code, out = _cli(tmp_path, *args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"error: {field} = " in err, err
    assert not out.exists()  # refused before the output folder (and any compile)


def test_resolve_names_the_member_and_keeps_own_counts():
    with pytest.raises(InputError, match=r"sweep member 1: tube\.thickness=-0\.001"):
        S.resolve("free-field", {"tube.thickness": [1e-3, -1e-3]}, sets=TINY, hold_pressure=HOLD)
    m = S.resolve("free-field", VARY, sets=TINY, hold_pressure=HOLD)
    assert len(m) == 4 and m.inputs[1] == {"tube.thickness": 0.85e-3, "tube.length": 0.302}
    # the shorter tube's own run would have fewer cells along it; the batch keeps the
    # reference's counts for every member
    assert m.own_cells[0] != m.own_cells[1] and m.disc.n_cells == m.own_cells[1]
    z = S.resolve("free-field", VARY, cartesian=False, sets=TINY, hold_pressure=HOLD)
    assert [i["tube.length"] for i in z.inputs] == [0.29, 0.302]


def test_plan_chunk_fits_the_budget():
    m = S.resolve("free-field", VARY, sets=TINY, hold_pressure=HOLD)
    chunk, parts = S.plan_chunk(m, None, None)
    assert chunk == 4 and parts["total"] <= parts["budget"]
    per = parts["state_per_member"] + parts["histories_per_member"]
    fixed = parts["process"] + parts["results"]
    chunk, parts = S.plan_chunk(m, int(fixed + 2.5 * per), None)
    assert chunk == 2 and parts["total"] == fixed + 2 * per
    with pytest.raises(InputError, match="--chunk"):
        S.plan_chunk(m, int(fixed + 2.5 * per), 3)
    with pytest.raises(InputError, match="--max-memory"):
        S.plan_chunk(m, int(fixed + 0.5 * per), None)
    with pytest.raises(InputError, match="--chunk"):
        S.plan_chunk(m, None, 0)


def _synthetic(batch, chunk, *, progress=False):
    """Histories in place of the coupled run's: member i's sensor a pulse of 1 + i MPa over
    the start pressure peaking at step 3 + i; member 2 stopped after 6 steps, unphysical."""
    n, R, ns = len(batch), batch.max_steps, len(batch.disc.sensor_names)
    t = np.tile(1e-6 * np.arange(1, R + 1), (n, 1))
    k = np.arange(R)[None, :]
    peak = 3 + np.arange(n)[:, None]
    p = HOLD + 1e6 * (1 + np.arange(n))[:, None] * np.exp(-((k - peak) ** 2) / 2.0)
    valid = k < np.where(np.arange(n) == 2, 6, 8)[:, None]
    hist = {"t": t, "sensors": np.repeat(p[:, :, None], ns, axis=2), "r_min": np.ones((n, R))}
    for e in ("fluid_kinetic", "shell_strain"):
        hist[e] = np.cumsum(np.ones((n, R)), axis=1)
    result = np.where(np.arange(n) == 2, 1, 0).astype(np.int32)
    out = {"result": result, "n_steps": valid.sum(1), "history": hist, "valid": valid}
    return out, 0.0


def test_cli_writes_its_files(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(S, "run_batch", _synthetic)
    code, out = _cli(tmp_path, "--vary", "tube.thickness=0.85e-3,0.9e-3,0.95e-3", "--chunk", "2")
    assert code == 3, capsys.readouterr().err  # member 2 unphysical: results saved, exit 3
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert [r["status"] for r in rows] == ["no-collapse", "no-collapse", "unphysical"]
    assert [float(r["tube.thickness"]) for r in rows] == [0.85e-3, 0.9e-3, 0.95e-3]
    for i, r in enumerate(rows):
        assert float(r["peak_pressure_sensor2_Pa"]) == pytest.approx(HOLD + 1e6 * (1 + i))
        assert float(r["peak_time_sensor2_s"]) == pytest.approx(1e-6 * (4 + i))
        assert math.isnan(float(r["collapse_pressure_Pa"]))
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["chunk"] == 2 and meta["case"] == "free-field" and len(meta["members"]) == 3
    assert meta["vary"] == {"tube.thickness": [0.85e-3, 0.9e-3, 0.95e-3]}
    with h5py.File(out / "sweep.h5") as f:
        assert f.attrs["dtype"] == "float32" and sorted(f["members"]) == ["0", "1", "2"]
        m = f["members/2"]
        assert m.attrs["status"] == "unphysical" and m["time"].shape == (6,)
        assert m["sensors/sensor2/pressure"].shape == (6,) and "shell_strain" in m["energy"]
    assert (out / "sweep.png").stat().st_size > 10_000
    # a second sweep into the folder needs --overwrite
    code, _ = _cli(tmp_path, "--vary", "tube.thickness=0.85e-3,0.9e-3")
    assert code == 2 and "--overwrite" in capsys.readouterr().err


# -- slow: the coupled run itself --------------------------------------------------------------
@pytest.fixture(scope="module")
def batch():
    return S.prepare("free-field", VARY, sets=TINY, dtype="float64", hold_pressure=HOLD)


@pytest.fixture(scope="module")
def chunked(batch):
    return S.run_batch(batch, 3)[0]  # 4 members: a chunk of 3, then 1 padded to 3


@pytest.mark.slow
def test_vmapped_sweep_equals_a_loop_of_single_runs(batch, chunked):
    """Each member's histories from the batched run against its own single-member run, to
    1e-10 (float64); the members differ (their steps with the tube's length, through the
    grid at the shared counts; their strain energy with both keys)."""
    for i in range(len(batch)):
        one = S.run_member(batch, i)
        assert int(one["result"]) == int(chunked["result"][i]) == 0
        assert int(one["n_steps"]) == int(chunked["n_steps"][i]) > 0
        for k in ("t", "sensors", "fluid_kinetic", "shell_strain"):
            np.testing.assert_allclose(
                chunked["history"][k][i], one["history"][k], rtol=1e-10, atol=1e-300, err_msg=k
            )
    strain = chunked["history"]["shell_strain"][:, chunked["n_steps"][0] - 1]
    assert np.unique(strain).size == len(batch)
    assert np.unique(chunked["history"]["t"][:, 0]).size == 2


@pytest.mark.slow
def test_chunked_equals_unchunked(batch, chunked):
    whole = S.run_batch(batch, 4)[0]
    np.testing.assert_array_equal(whole["valid"], chunked["valid"])
    for k in ("t", "sensors", "fluid_kinetic", "shell_strain"):
        np.testing.assert_allclose(
            whole["history"][k], chunked["history"][k], rtol=1e-10, atol=1e-300, err_msg=k
        )


@pytest.mark.slow
def test_cli_end_to_end(tmp_path, batch, chunked):
    """The CLI's sweep of the same members (its chunk of 3 the compiled program above):
    exit 0 and the table's peaks those of the batched histories."""
    vary = [f"--vary={k}={','.join(str(v) for v in vs)}" for k, vs in VARY.items()]
    code, out = _cli(tmp_path, *vary, "--dtype", "float64", "--chunk", "3")
    assert code == 0
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    for i, r in enumerate(rows):
        v = chunked["valid"][i]
        peak = np.max(chunked["history"]["sensors"][i][v, 0])
        assert float(r["peak_pressure_sensor2_Pa"]) == pytest.approx(peak, rel=1e-9)
        assert r["status"] == "no-collapse"


@pytest.mark.slow
def test_predictor_start(batch):
    """With the predictor (the default start), each member starts at its own collapse
    pressure: a thicker wall collapses at a higher pressure, and the first record's sensor
    pressure is its start pressure (the water at rest) to 1 %."""
    vary = {"tube.thickness": [0.85e-3, 0.9e-3, 0.95e-3]}
    res = S.sweep("free-field", vary, sets=TINY, dtype="float64", chunk=3)
    pc = res.collapse_pressure
    assert np.all(np.diff(pc) > 0) and np.all(res.start_pressure > pc)
    first = res.history["sensors"][:, 0, 0]
    np.testing.assert_allclose(first, res.start_pressure, rtol=1e-2)
