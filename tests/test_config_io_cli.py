"""Case files, results.h5, plots and the command line, against a fake case kind (fast, no JAX
compile)."""

from __future__ import annotations

import json
import os
import pathlib
import stat
import subprocess
import sys

import h5py
import numpy as np
import pytest

import jaximplode
import jaximplode.io as jio
from jaximplode.cases.registry import CASES, KINDS, BuiltinCase, CaseKind
from jaximplode.cli import main
from jaximplode.config import apply_overrides, check_unknown_keys, dump_case, load_case
from jaximplode.errors import InputError
from jaximplode.output import RunOutput
from jaximplode.plot import make_plots

# --------------------------------------------------------------------------------------------
# A fake kind: a deterministic synthetic "run" with 1D fields, two sensors and energies.

DEFAULTS = {
    "scheme": "hllc",
    "grid": {"cells": 40, "length": 1.0},
    "time": {"t_end": 1e-3, "samples": 30, "snapshots": 3},
    "physics": {"amplitude": 1e5, "unphysical": False, "interrupt": False},
    "sensors": {"s1": {"position": [0.25]}, "s2": {"position": [0.75]}},
    "materials": {"water": {"rho": 1000.0}, "air": {"rho": 1.2}},
}


def fake_run(case, *, dtype, progress):
    nx, length = case["grid"]["cells"], case["grid"]["length"]
    t = np.linspace(0.0, case["time"]["t_end"], case["time"]["samples"])
    amp = case["physics"]["amplitude"]
    sensors = {}
    for name, s in case["sensors"].items():
        x0 = s["position"][0]
        sensors[name] = (tuple(s["position"]), 1e5 + amp * np.sin(2e3 * np.pi * t + x0))
    x = (np.arange(nx) + 0.5) * length / nx
    ts = np.linspace(0.0, t[-1], case["time"]["snapshots"])
    alpha = np.stack([(x < 0.5 + 0.1 * k).astype(float) for k in range(ts.size)])
    fields = {
        "time": ts,
        "coords": {"x": x},
        "density": 1000.0 * alpha + 1.2 * (1 - alpha),
        "pressure": 1e5 + amp * alpha,
        "velocity": np.stack([np.outer(np.ones(ts.size), np.sin(x))], axis=-1),
        "volume_fraction": {"water": alpha, "air": 1 - alpha},
    }
    out = RunOutput(
        status="done",
        time=t,
        sensors=sensors,
        energy={"fluid_kinetic": amp * t, "external_work": 2 * amp * t},
        totals={"mass_water": np.full(t.shape, 3.0), "energy": 1.0 + 1e-9 * t},
        fields=fields,
        summary={
            **{f"peak_pressure_{n}": float(p.max()) for n, (_, p) in sensors.items()},
            **{f"min_pressure_{n}": float(p.min()) for n, (_, p) in sensors.items()},
            "peak_fluid_speed": 1.0,
            "collapse_time": float("nan"),
        },
    )
    if case["physics"]["unphysical"]:
        out.status = "unphysical"
        out.diagnosis = "negative pressure in cell 7 at step 12, t = 1e-4 s"
    if case["physics"]["interrupt"]:
        raise KeyboardInterrupt(out)
    return out


def fake_collapse(case):
    return {"collapse_pressure_Pa": 3.59e6 * case["grid"]["length"], "lobes": 2}


def fake_validate(case):
    if case["grid"]["cells"] <= 0:
        raise InputError("grid.cells", case["grid"]["cells"], "> 0")


@pytest.fixture(autouse=True)
def fake_kind(monkeypatch, tmp_path):
    import jaximplode.cases  # noqa: F401  (populate the registry first)

    kind = CaseKind(
        name="fake",
        defaults=DEFAULTS,
        run=fake_run,
        collapse=fake_collapse,
        validate=fake_validate,
        open_keys=("sensors", "materials"),
    )
    monkeypatch.setitem(KINDS, "fake", kind)
    monkeypatch.setitem(
        CASES,
        "fake-tube",
        BuiltinCase("fake-tube", "a fake shock tube", "fake", {"grid": {"cells": 20}}),
    )
    monkeypatch.chdir(tmp_path)
    return kind


def write(path, text):
    path = pathlib.Path(path)
    path.write_text(text)
    return str(path)


# --------------------------------------------------------------------------------------------
# config


def test_load_builtin_resolves_defaults_then_overrides():
    case = load_case("fake-tube")
    assert case["kind"] == "fake" and case["name"] == "fake-tube"
    assert case["grid"] == {"cells": 20, "length": 1.0}
    assert case["materials"]["water"]["rho"] == 1000.0
    case["grid"]["cells"] = 1  # the defaults are not shared with the case
    assert KINDS["fake"].defaults["grid"]["cells"] == 40


def test_overrides_parsing_and_coercion():
    case = load_case("fake-tube")
    apply_overrides(
        case,
        [
            "grid.length=2",
            "grid.cells=4e2",
            "time.t_end=5e-4",
            "physics.unphysical=true",
            "scheme=roe",
            "sensors.s3.position=[0.5]",
            "sensors.s1.position=[1, 0]",
            "materials.steel={rho = 7800}",
        ],
    )
    assert case["grid"]["length"] == 2.0 and isinstance(case["grid"]["length"], float)
    assert case["grid"]["cells"] == 400 and isinstance(case["grid"]["cells"], int)
    assert case["time"]["t_end"] == 5e-4
    assert case["physics"]["unphysical"] is True
    assert case["scheme"] == "roe"
    assert case["sensors"]["s3"] == {"position": [0.5]}
    assert case["sensors"]["s1"]["position"] == [1.0, 0.0]
    assert all(isinstance(v, float) for v in case["sensors"]["s1"]["position"])
    assert case["materials"]["steel"] == {"rho": 7800}
    apply_overrides(case, ["scheme=1"])  # a string field keeps the text
    assert case["scheme"] == "1"


@pytest.mark.parametrize(
    "item, field",
    [
        ("grid.cels=400", "grid.cels"),
        ("nope.x=1", "nope.x"),
        ("grid.length=abc", "grid.length"),
        ("grid.cells=1.5", "grid.cells"),
        ("grid.cells.x=1", "grid.cells.x"),
        ("physics.unphysical=1", "physics.unphysical"),
        ("grid", "--set"),
    ],
)
def test_bad_overrides_raise_input_error(item, field):
    case = load_case("fake-tube")
    with pytest.raises(InputError) as info:
        apply_overrides(case, [item])
    assert info.value.field == field
    assert field in str(info.value)


def test_unknown_keys_all_reported():
    case = load_case("fake-tube")
    case["grid"]["cels"] = 3
    case["foo"] = {"bar": 1}
    case["sensors"]["anything"] = {"position": [0.1]}  # open table: free keys
    with pytest.raises(InputError) as info:
        check_unknown_keys(case, "fake")
    msg = str(info.value)
    assert info.value.field == "grid.cels, foo"
    assert "known keys of [grid]: cells, length" in msg
    assert "did you mean grid.cells?" in msg


def test_unknown_overrides_all_reported():
    case = load_case("fake-tube")
    with pytest.raises(InputError) as info:
        apply_overrides(case, ["grid.cels=1", "grid.length=2", "phys.amplitude=3"])
    assert info.value.field == "grid.cels, phys.amplitude"
    assert "did you mean grid.cells?" in str(info.value)
    assert "did you mean physics?" in str(info.value)


def test_set_name():
    case = apply_overrides(load_case("fake-tube"), ["name=trial-3"])
    assert case["name"] == "trial-3"
    with pytest.raises(InputError):
        apply_overrides(case, ["name=../x"])


def test_dump_case_round_trips(tmp_path):
    case = load_case("fake-tube")
    apply_overrides(case, ["grid.length=2.5", "sensors.s3.position=[0.5]"])
    text = dump_case(case)
    assert text.startswith('kind = "fake"')
    again = load_case(write(tmp_path / "again.toml", text))
    assert again == case


def test_case_file_with_base_and_kind(tmp_path):
    case = load_case(write(tmp_path / "mine.toml", 'base = "fake-tube"\n[grid]\nlength = 3\n'))
    assert case["name"] == "mine" and case["grid"] == {"cells": 20, "length": 3.0}
    case = load_case(write(tmp_path / "k.toml", 'kind = "fake"\n'))
    assert case["grid"]["cells"] == 40
    for text, field in [
        ("[grid]\ncells = 3\n", "kind"),
        ('kind = "nope"\n', "kind"),
        ('base = "nope"\n', "base"),
        ('kind = "fake"\n[grid]\nlength = "long"\n', "grid.length"),
    ]:
        with pytest.raises(InputError) as info:
            load_case(write(tmp_path / "bad.toml", text))
        assert info.value.field == field
    with pytest.raises(InputError):
        load_case(write(tmp_path / "broken.toml", "kind = \n"))
    with pytest.raises(InputError):
        load_case("no-such-case")


# --------------------------------------------------------------------------------------------
# CLI


def test_cases_lists_names(capsys):
    assert main(["cases"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "fake-tube  a fake shock tube" in lines
    assert all("  " in line for line in lines)


def test_run_writes_results_layout(tmp_path, capsys):
    assert main(["run", "fake-tube", "--no-progress"]) == 0
    outdir = tmp_path / "runs" / "fake-tube"
    names = sorted(p.name for p in outdir.iterdir())
    assert names == ["case.toml", "energy.png", "fields.png", "pressure.png", "results.h5"]

    with h5py.File(outdir / "results.h5", "r") as f:
        attrs = dict(f.attrs)
        assert attrs["jaximplode_version"] == jaximplode.__version__
        assert attrs["case"] == (outdir / "case.toml").read_text()
        assert attrs["dtype"] == "float32"
        assert isinstance(attrs["device"], str) and attrs["device"]
        assert attrs["wall_time_s"] >= 0.0
        assert attrs["status"] == "done"
        nt = f["time"].shape[0]
        assert nt == 30
        for name, x0 in [("s1", 0.25), ("s2", 0.75)]:
            assert f[f"sensors/{name}/pressure"].shape == (nt,)
            np.testing.assert_array_equal(f[f"sensors/{name}"].attrs["position"], [x0])
        assert set(f["energy"]) == {"fluid_kinetic", "external_work"}
        assert set(f["totals"]) == {"mass_water", "energy"}
        assert f["fields/time"].shape == (3,)
        assert f["fields/coords/x"].shape == (20,)
        assert f["fields/density"].shape == (3, 20)
        assert f["fields/pressure"].shape == (3, 20)
        assert f["fields/velocity"].shape == (3, 20, 1)
        assert set(f["fields/volume_fraction"]) == {"water", "air"}
        assert "shell" not in f
        summary = dict(f["summary"].attrs)
        assert {"peak_pressure_s1", "min_pressure_s2", "peak_fluid_speed"} <= set(summary)
        assert "diagnosis" not in summary


def test_run_float64_and_out_dir(tmp_path):
    assert main(["run", "fake-tube", "--out", "elsewhere", "--dtype", "float64"]) == 0
    assert jio.read_summary(tmp_path / "elsewhere" / "results.h5")["dtype"] == "float64"


def test_case_toml_reruns_to_same_results(tmp_path):
    assert main(["run", "fake-tube", "--out", "a", "--set", "grid.length=2", "--no-progress"]) == 0
    assert main(["run", "a/case.toml", "--out", "b", "--no-progress"]) == 0
    ra, rb = (
        jio.read_results(tmp_path / "a/results.h5"),
        jio.read_results(tmp_path / "b/results.h5"),
    )
    assert ra["attrs"]["case"] == rb["attrs"]["case"]
    assert load_case("a/case.toml") == load_case("b/case.toml")

    def compare(x, y):
        assert type(x) is type(y)
        if isinstance(x, dict):
            assert set(x) == set(y)
            for k in x:
                if k != "wall_time_s":
                    compare(x[k], y[k])
        else:
            np.testing.assert_array_equal(x, y)

    compare(ra, rb)
    assert ra["fields"]["coords"]["x"][-1] > 1.5  # the override was kept


def test_unknown_key_via_set_exits_2(capsys):
    assert main(["run", "fake-tube", "--set", "grid.cels=400"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "grid.cels" in err and "Traceback" not in err
    assert not pathlib.Path("runs").exists()  # nothing written for invalid input


def test_unknown_key_in_file_exits_2(tmp_path, capsys):
    path = write(tmp_path / "c.toml", 'kind = "fake"\n[grid]\ncels = 3\n[physics]\nampl = 1\n')
    assert main(["run", path]) == 2
    err = capsys.readouterr().err
    assert "grid.cels" in err and "physics.ampl" in err


def test_validate_runs_before_run(capsys):
    assert main(["run", "fake-tube", "--set", "grid.cells=0"]) == 2
    assert "grid.cells = 0 is invalid: accepted > 0" in capsys.readouterr().err


def test_unphysical_exits_3_with_results(tmp_path, capsys):
    assert main(["run", "fake-tube", "--set", "physics.unphysical=true", "--no-progress"]) == 3
    err = capsys.readouterr().err
    assert "negative pressure in cell 7" in err
    summary = jio.read_summary(tmp_path / "runs/fake-tube/results.h5")
    assert summary["status"] == "unphysical"
    assert summary["diagnosis"].startswith("negative pressure")


def test_interrupt_exits_130_with_partial_results(tmp_path):
    assert main(["run", "fake-tube", "--set", "physics.interrupt=true"]) == 130
    summary = jio.read_summary(tmp_path / "runs/fake-tube/results.h5")
    assert summary["status"] == "interrupted"


def test_show_prints_json(tmp_path, capsys):
    assert main(["run", "fake-tube", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["show", "runs/fake-tube/results.h5"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "done" and "case" not in summary
    assert summary["collapse_time"] is None  # NaN -> null: strict JSON
    assert summary["peak_pressure_s1"] > 1e5
    assert main(["show", "missing.h5"]) == 2


def test_collapse_prints_json(tmp_path, capsys):
    assert main(["collapse", "fake-tube", "--set", "grid.length=2", "--out", "c"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result == {"collapse_pressure_Pa": 7.18e6, "lobes": 2}
    assert json.loads((tmp_path / "c/collapse.json").read_text()) == result


def test_help_everywhere(capsys):
    for argv in (["--help"], ["cases", "-h"], ["run", "-h"], ["collapse", "-h"], ["show", "-h"]):
        assert main(argv) == 0
    assert "--dtype" in capsys.readouterr().out
    assert main([]) == 2  # a command is required


def test_module_help_subprocess():
    proc = subprocess.run(
        [sys.executable, "-m", "jaximplode.cli", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0 and "collapse" in proc.stdout


# --------------------------------------------------------------------------------------------
# io and plots


def test_atomic_write_leaves_nothing_on_failure(tmp_path, monkeypatch):
    out = fake_run(load_case("fake-tube"), dtype="float32", progress=False)
    target = tmp_path / "res" / "results.h5"
    kwargs = dict(case_toml="kind = 'fake'\n", dtype="float32", device="cpu", wall_time_s=1.0)

    def boom(f, out):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(jio, "_write_fields", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        jio.write_results(target, out, **kwargs)
    assert list(target.parent.iterdir()) == []

    monkeypatch.undo()
    jio.write_results(target, out, **kwargs)
    before = target.read_bytes()
    monkeypatch.setattr(jio, "_write_summary", boom)
    with pytest.raises(RuntimeError):
        jio.write_results(target, out, **{**kwargs, "wall_time_s": 2.0})
    assert target.read_bytes() == before  # the old file is untouched
    assert [p.name for p in target.parent.iterdir()] == ["results.h5"]


def test_plots_2d_and_plot_selection(tmp_path):
    x, y = np.linspace(0, 1, 8), np.linspace(0, 0.5, 5)
    p = np.random.default_rng(0).random((2, 8, 5))
    out = RunOutput(
        status="done",
        time=np.linspace(0, 1, 4),
        sensors={"s": ((0.1, 0.2), np.array([1.0, 3.0, 0.5, 2.0]))},
        fields={
            "time": np.array([0.0, 1.0]),
            "coords": {"x": x, "y": y},
            "pressure": p,
            "density": p,
            "velocity": np.zeros((2, 8, 5, 2)),
            "volume_fraction": {"water": p, "air": 1 - p},
        },
        plots=("fields", "sensors", "not-a-plot"),
    )
    paths = make_plots(out, tmp_path / "plots")
    assert [q.name for q in paths] == ["fields.png", "pressure.png"]
    assert all(q.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for q in paths)
    assert sorted(q.name for q in (tmp_path / "plots").iterdir()) == ["fields.png", "pressure.png"]


# --------------------------------------------------------------------------------------------
# output folders: umask, reruns, --overwrite, --quiet; `jaximplode case`


def test_outputs_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        assert main(["run", "fake-tube", "--out", "u", "--quiet"]) == 0
    finally:
        os.umask(old)
    for p in (tmp_path / "u").iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o640, (p.name, oct(p.stat().st_mode))


def test_rerun_into_results_refuses_unless_overwrite(tmp_path, capsys):
    assert main(["run", "fake-tube", "--out", "r", "--quiet"]) == 0
    keep = tmp_path / "r" / "notes.txt"
    keep.write_text("mine")
    stale = tmp_path / "r" / "implosion.png"  # a plot jaximplode writes, not this kind
    stale.write_bytes(b"old")
    capsys.readouterr()
    assert main(["run", "fake-tube", "--out", "r", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "--overwrite" in err and "results.h5" in err
    assert main(["run", "fake-tube", "--out", "r", "--quiet", "--overwrite"]) == 0
    assert keep.read_text() == "mine" and not stale.exists()
    assert jio.read_summary(tmp_path / "r" / "results.h5")["status"] == "done"


def test_quiet_prints_nothing_on_success(capsys):
    assert main(["run", "fake-tube", "--out", "q", "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["run", "fake-tube", "--out", "q2"]) == 0
    assert "wrote" in capsys.readouterr().err
    assert main(["collapse", "fake-tube", "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_case_command_prints_resolved_toml(tmp_path, capsys):
    assert main(["case", "fake-tube"]) == 0
    text = capsys.readouterr().out
    path = tmp_path / "start.toml"
    path.write_text(text)
    case = load_case(str(path))
    assert case == {**load_case("fake-tube"), "name": "fake-tube"}
    assert main(["case", "no-such-case"]) == 2
