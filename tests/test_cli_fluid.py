"""The fluid cases through the command line: results.h5 layout, failures, re-runs."""

import json

import h5py
import numpy as np

from jaximplode.cli import main


def test_run_sod_writes_interface_layout(tmp_path, capsys):
    out = tmp_path / "sod"
    assert main(["run", "sod", "--out", str(out), "--set", "grid.cells=60", "--no-progress"]) == 0
    with h5py.File(out / "results.h5") as f:
        assert f.attrs["status"] == "done"
        for k in ("jaximplode_version", "case", "dtype", "device", "wall_time_s"):
            assert k in f.attrs
        t = f["time"][:]
        assert t[0] == 0 and abs(t[-1] - 0.2) < 1e-6 and np.all(np.diff(t) > 0)
        assert f["sensors/mid/pressure"].shape == t.shape
        assert list(f["sensors/mid"].attrs["position"]) == [0.5]
        assert f["energy/fluid_kinetic"].shape == t.shape
        nsnap = f["fields/time"].shape[0]
        assert f["fields/density"].shape == (nsnap, 60)
        assert f["fields/velocity"].shape == (nsnap, 60, 1)
        assert f["fields/volume_fraction/gas"].shape == (nsnap, 60)
        assert f["fields/coords/x"].shape == (60,)
        assert "peak_pressure_mid" in f["summary"].attrs
    assert (out / "case.toml").exists() and (out / "pressure.png").exists()
    capsys.readouterr()
    assert main(["show", str(out / "results.h5")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "done" and summary["steps"] > 10
    # The resolved case re-runs as is, to the same answer.
    out2 = tmp_path / "again"
    assert main(["run", str(out / "case.toml"), "--out", str(out2), "--no-progress"]) == 0
    with h5py.File(out / "results.h5") as a, h5py.File(out2 / "results.h5") as b:
        np.testing.assert_array_equal(a["fields/density"][:], b["fields/density"][:])


def test_unphysical_run_exits_3_with_diagnosis_and_partial_results(tmp_path, capsys):
    out = tmp_path / "bad"
    # A prescribed time step 20x the CFL limit: the CFL check stops the run.
    rc = main(
        [
            "run",
            "sod",
            "--out",
            str(out),
            "--set",
            "grid.cells=40",
            "--set",
            "numerics.dt=0.05",
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 3
    assert "CFL" in err and "step" in err and "t =" in err and "cell" in err
    with h5py.File(out / "results.h5") as f:
        assert f.attrs["status"] == "unphysical"
        assert "diagnosis" in f["summary"].attrs
        assert f["fields/time"].shape[0] >= 1


AXI = """
kind = "fluid"
name = "axi-bubble"
[grid]
geometry = "axisymmetric"
[grid.r]
points = [0.0, 2e-3, 6e-3]
cells = [10, 4]
ratios = [1.0, 1.1]
[grid.z]
points = [-6e-3, -2e-3, 2e-3, 6e-3]
cells = [4, 20, 4]
ratios = [0.9, 1.0, 1.1]
[materials.water]
eos = "mie-gruneisen"
[materials.air]
eos = "ideal-gas"
gamma = 1.4
[initial]
material = "water"
density = 1000.0
pressure = 1e6
velocity = [0.0, 0.0]
[[regions]]
shape = "sphere"
centre = [0.0, 0.0]
radius = 1e-3
material = "air"
density = 1.2
pressure = 1e5
velocity = [0.0, 0.0]
[boundaries]
r_hi = "nonreflecting"
z_lo = "nonreflecting"
z_hi = "nonreflecting"
far_pressure = 1e6
[run]
t_end = 1e-6
snapshots = 2
[sensors]
wall = [0.0, 1.5e-3]
"""


def test_axisymmetric_case_file(tmp_path):
    path = tmp_path / "axi.toml"
    path.write_text(AXI)
    out = tmp_path / "axi"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 0
    with h5py.File(out / "results.h5") as f:
        assert f.attrs["status"] == "done"
        assert f["fields/pressure"].shape == (3, 14, 28)
        assert f["fields/velocity"].shape == (3, 14, 28, 2)
        assert set(f["fields/coords"]) == {"r", "z"}
        # The bubble is drawn exactly: gas volume = 4/3 pi R^3 (inscribed 512-gon).
        v = f["totals/volume_air"][0]
        assert abs(v / (4 / 3 * np.pi * 1e-9) - 1) < 1e-3
    assert (out / "fields.png").exists()
