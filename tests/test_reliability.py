"""Bad input is refused with exit 2 before any compile, file and folder errors are clean
messages, and the memory guard refuses a run that would not fit (the CLI, in process)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from jaximplode import memory
from jaximplode.cases.registry import CASES
from jaximplode.cli import main
from jaximplode.config import apply_overrides, load_case
from jaximplode.errors import InputError
from jaximplode.io import write_results
from jaximplode.output import RunOutput


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def _field(sets, name="sod", kind_validate=True):
    """The InputError field of a built-in case with `sets` applied, through validation."""
    from jaximplode.config import check_unknown_keys, get_kind

    case = load_case(name)
    with pytest.raises(InputError) as e:
        apply_overrides(case, sets)
        kind = get_kind(case["kind"])
        check_unknown_keys(case, kind)
        kind.validate(case)
    assert "np.float" not in str(e.value)
    return e.value.field, str(e.value)


# -- the failures of issue 31, each refused with exit 2 ------------------------------------


def test_out_under_a_file_or_proc_exits_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "sod", "--out", str(blocker / "sub"), "--no-progress"]) == 2
    assert "--out" in _err(capsys)
    assert main(["run", "sod", "--out", str(blocker), "--no-progress"]) == 2
    assert "not a folder" in _err(capsys)
    if pathlib.Path("/proc/self").exists():
        assert main(["run", "sod", "--out", "/proc/jaximplode-test", "--no-progress"]) == 2
        assert "--out" in _err(capsys)


def _results_file(path) -> pathlib.Path:
    t = np.linspace(0.0, 1e-3, 4000)
    out = RunOutput(
        status="done",
        time=t,
        energy={"fluid_kinetic": np.sin(t)},
        fields={"time": t[:3], "density": np.linspace(0, 1, 3 * 6000).reshape(3, 6000)},
        summary={"peak_fluid_speed": 1.5},
    )
    return write_results(path, out, case_toml="", dtype="float32", device="cpu", wall_time_s=1)


def test_show_damaged_or_foreign_hdf5_exits_2_never_a_traceback(tmp_path, capsys):
    good = _results_file(tmp_path / "good.h5")
    data = good.read_bytes()
    rng = np.random.default_rng(0)
    codes = []
    for i, offset in enumerate(range(0, len(data), len(data) // 40)):
        bad = bytearray(data)
        bad[offset : offset + 512] = rng.integers(0, 256, 512, dtype=np.uint8).tobytes()
        path = tmp_path / f"bad{i}.h5"
        path.write_bytes(bytes(bad))
        rc = main(["show", str(path)])
        captured = capsys.readouterr()
        assert "Traceback" not in captured.err
        assert rc in (0, 2), rc
        if rc == 0:  # the damage missed the summary's metadata: it still reads
            json.loads(captured.out)
        codes.append(rc)
    assert 2 in codes  # damage in the superblock is detected
    half = tmp_path / "half.h5"
    half.write_bytes(data[: len(data) // 2])
    assert main(["show", str(half)]) == 2
    assert "readable HDF5" in _err(capsys)
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.arange(3)
    assert main(["show", str(foreign)]) == 2
    assert "a jaximplode results file" in _err(capsys)
    assert main(["show", str(tmp_path / "missing.h5")]) == 2
    assert "no such file" in _err(capsys)


@pytest.mark.parametrize(
    "name, sets, field",
    [
        ("specimen", ["tube.length=inf"], "tube.length"),
        ("specimen", ["material.E=inf"], "material.E"),
        ("specimen", ["material.E=nan"], "material.E"),
        ("specimen", ["tube.thickness=0.03"], "tube.thickness"),
        ("specimen", ["tube.length=1e300"], "tube.length"),
        ("specimen", ["material.E=1e300"], "material.E"),
        ("sod", ["grid.cells=1e9"], "grid.cells"),
        ("sod", ["run.max_steps=-1"], "run.max_steps"),
        ("sod", ["initial.pressure=-1"], "initial.pressure"),
        ("water-air-shock-tube", ["initial.pressure=-1e5"], "initial.pressure"),
        ("experiment", ["run.max_steps=-1"], "run.max_steps"),
        ("experiment", ["grid.cell_size=1e-9"], "grid.cell_size"),
        ("experiment", ["water.rho0=-1"], "water.rho0"),
        ("experiment", ["grid.refined_length=-0.1"], "grid.refined_length"),
        ("experiment", ["setup.confinement_length=inf"], "setup.confinement_length"),
        ("experiment", ["sensors.s=[0.05, 1e9]"], "sensors.s"),
        ("experiment", ["numerics.limiter=nan"], "numerics.limiter"),
        ("experiment", ["numerics.reconstruction=weno"], "numerics.reconstruction"),
    ],
)
def test_bad_values_name_their_field(name, sets, field):
    got, msg = _field(sets, name)
    assert got == field, msg


def test_region_outside_the_domain_is_refused():
    got, msg = _field(
        [
            'regions=[{shape = "box", lo = [2.0], hi = [3.0], material = "gas", '
            "density = 1.0, pressure = 1.0}]"
        ]
    )
    assert got == "regions[0]" and "overlaps the domain [0, 1]" in msg


def test_messages_show_plain_numbers():
    _, msg = _field(["numerics.cfl=1.5"])
    assert "numerics.cfl = 1.5 is invalid" in msg
    assert str(InputError("a", np.float64(2.5), "x")).startswith("a = 2.5 is")
    assert "np." not in str(InputError("a", [np.float32(1), np.int64(2)], "x"))


def test_case_directory_or_missing_file(tmp_path, capsys):
    assert main(["run", str(tmp_path), "--no-progress"]) == 2
    assert "is a directory" in _err(capsys)
    assert main(["run", str(tmp_path / "nope.toml"), "--no-progress"]) == 2
    assert "not found" in _err(capsys)
    assert main(["run", "sodd", "--no-progress"]) == 2
    assert "did you mean sod" in _err(capsys)


def test_huge_grid_is_refused_quickly_without_allocating():
    t0 = time.perf_counter()
    got, _ = _field(["grid.cells=1e9"])
    assert got == "grid.cells" and time.perf_counter() - t0 < 5.0


# -- the memory guard ------------------------------------------------------------------------


def test_parse_size():
    assert memory.parse_size("8G") == 8 * 2**30
    assert memory.parse_size("512M") == 512 * 2**20
    assert memory.parse_size("1.5GiB") == int(1.5 * 2**30)
    assert memory.parse_size("2e9") == 2_000_000_000
    for bad in ("-1G", "0", "lots", "8X", "nan"):
        with pytest.raises(InputError) as e:
            memory.parse_size(bad)
        assert e.value.field == "--max-memory"


def test_snapshots_1e9_is_refused_by_the_guard(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    t0 = time.perf_counter()
    assert main(["run", "sod", "--set", "run.snapshots=1e9", "--no-progress"]) == 2
    assert not (tmp_path / "runs").exists()  # refused before the output folder is made
    err = _err(capsys)
    assert "run.snapshots" in err and "estimated" in err and "--max-memory" in err
    assert time.perf_counter() - t0 < 10.0


def test_guard_budget_default_and_override(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(memory, "available_memory", lambda: 4 * 2**30)
    assert memory.default_budget() == 4 * 2**30 - int(0.1 * 4 * 2**30)
    case = load_case("sod")
    apply_overrides(case, ["grid.cells=5e6", "run.snapshots=1"])
    est = memory.estimate(case, "float32")
    assert est.parts["state"] == memory.STEP_WORK_COPIES * 3 * 5_000_000 * 4
    with pytest.raises(InputError) as e:
        memory.check(case, "float32")  # 2.2 GiB of state, 1.3 GiB of snapshots
    assert e.value.field == "grid.cells" and "memory budget of 3.6 GiB" in str(e.value)
    memory.check(case, "float32", budget=64 * 2**30)
    # a budget below the process itself names --max-memory
    assert main(["run", "sod", "--max-memory", "1M", "--out", str(tmp_path / "o")]) == 2
    assert "--max-memory" in _err(capsys)
    assert not (tmp_path / "o").exists()  # refused before anything is written


def test_collapse_guard_names_the_mesh():
    case = load_case("specimen")
    apply_overrides(case, ["mesh.n_theta=4096", "mesh.n_z=1025"])
    with pytest.raises(InputError) as e:
        memory.check(case, "float64", budget=64 * 2**30, collapse=True)
    assert e.value.field == "mesh.n_theta"


@pytest.mark.slow
def test_estimate_bounds_the_measured_peak(tmp_path):
    """A small float32 sod run in a fresh process: the estimate is above its peak resident
    memory and within a factor of two of it (slow: 10 to 40 s for a new process's import,
    compile and plots)."""
    n = 20000
    sets = [f"grid.cells={n}", "run.t_end=0.002", "run.snapshots=4"]
    case = load_case("sod")
    apply_overrides(case, sets)
    est = memory.estimate(case, "float32").total
    code = (
        "import resource, sys\n"
        "from jaximplode.cli import main\n"
        f"rc = main(['run', 'sod', '--out', {str(tmp_path / 'o')!r}, '--quiet', "
        + ", ".join(f"'--set', {s!r}" for s in sets)
        + "])\n"
        "print(rc, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
    )
    rc, peak = out.stdout.split()[-2:]
    assert rc == "0", out.stderr
    peak = int(peak)
    assert peak <= est <= 2 * peak, (peak, est)


@pytest.mark.parametrize("name", sorted(CASES))
def test_case_command_round_trips_every_builtin(name, tmp_path, capsys):
    assert main(["case", name]) == 0
    path = tmp_path / f"{name}.toml"
    path.write_text(capsys.readouterr().out)
    assert load_case(str(path)) == load_case(name)


def test_kind_of_the_wrong_type_is_refused(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("kind = [1, 2]\n")
    with pytest.raises(InputError) as e:
        load_case(str(path))
    assert e.value.field == "kind"
