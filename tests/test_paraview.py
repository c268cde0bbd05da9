"""XDMF output read back by an independent reader (meshio's XDMF time-series reader)."""

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

from jaximplode.errors import InputError  # noqa: E402
from jaximplode.io import write_results  # noqa: E402
from jaximplode.output import RunOutput  # noqa: E402
from jaximplode.paraview import write_xdmf  # noqa: E402

rng = np.random.default_rng(0)

GRIDS = {
    "1d": {"x": np.linspace(0.0, 1.0, 7)},
    "axisymmetric": {"r": np.linspace(0.01, 0.1, 5), "z": np.linspace(-0.2, 0.3, 6)},
    "polar": {
        "r": np.linspace(0.01, 0.1, 4),
        "theta": np.linspace(0.0, np.pi / 2, 3),
        "z": np.linspace(0.0, 0.2, 5),
    },
}


def _results(tmp_path, coords, shell=None):
    shape = tuple(len(c) for c in coords.values())
    nt = 3
    fields = {
        "time": np.array([0.0, 1e-4, 2e-4]),
        "coords": coords,
        "density": rng.random((nt,) + shape),
        "pressure": rng.random((nt,) + shape) * 1e5,
        "velocity": rng.random((nt,) + shape + (len(shape),)),
        "volume_fraction": {"water": rng.random((nt,) + shape)},
    }
    out = RunOutput(status="done", time=np.linspace(0, 2e-4, 5), fields=fields, shell=shell)
    path = tmp_path / "results.h5"
    write_results(path, out, case_toml="", dtype="float64", device="cpu", wall_time_s=0.0)
    return path, fields


@pytest.mark.parametrize("kind", sorted(GRIDS))
def test_fields_read_back_by_meshio(kind, tmp_path):
    coords = GRIDS[kind]
    path, fields = _results(tmp_path, coords)
    written = {p.name for p in write_xdmf(tmp_path)}
    assert written == {"fields.xdmf", "paraview.h5"}
    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "fields.xdmf")) as reader:
        points, cells = reader.read_points_cells()
        n = int(np.prod([len(c) for c in coords.values()]))
        assert points.shape == (n, 3)
        # the points are the cell centres, in the arrays' C order
        axes = list(coords.values())
        first, last = [a[0] for a in axes], [a[-1] for a in axes]
        if kind == "axisymmetric":
            np.testing.assert_allclose(points[0], [first[0], 0.0, first[1]])
            np.testing.assert_allclose(points[-1], [last[0], 0.0, last[1]])
        elif kind == "polar":
            r, th, z = last
            np.testing.assert_allclose(points[-1], [r * np.cos(th), r * np.sin(th), z])
        else:
            np.testing.assert_allclose(points[:, 0], axes[0])
        expected = {"1d": "line", "axisymmetric": "quad", "polar": "hexahedron"}[kind]
        assert [c.type for c in cells] == [expected]
        n_cells = int(np.prod([len(c) - 1 for c in coords.values()]))
        assert len(cells[0].data) == n_cells
        assert reader.num_steps == 3
        for k in range(3):
            t, pdata, _ = reader.read_data(k)
            assert t == fields["time"][k]
            np.testing.assert_array_equal(pdata["pressure"], fields["pressure"][k].ravel())
            np.testing.assert_array_equal(
                pdata["volume_fraction_water"], fields["volume_fraction"]["water"][k].ravel()
            )
            v = pdata["velocity"]
            d = len(coords)
            assert v.shape == (n, 3)
            np.testing.assert_array_equal(v[:, :d], fields["velocity"][k].reshape(n, d))
            np.testing.assert_array_equal(v[:, d:], 0.0)


def test_shell_time_series_has_each_snapshot_geometry(tmp_path):
    n_theta, n_z = 8, 4
    th = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)[:, None]
    z = np.linspace(0, 0.1, n_z)[None, :]
    X = np.stack(
        [
            np.stack(np.broadcast_arrays(a * np.cos(th), a * np.sin(th), z), axis=-1)
            for a in (0.02, 0.015, 0.01)
        ]
    )
    shell = {"time": np.array([0.0, 1e-4, 2e-4]), "positions": X, "thickness": np.array(1e-3)}
    _results(tmp_path, GRIDS["axisymmetric"], shell=shell)
    write_xdmf(tmp_path / "results.h5")
    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "shell.xdmf")) as reader:
        assert reader.num_steps == 3
        for k in range(3):
            reader.mesh_grid = reader.collection[k]  # each snapshot has its own geometry
            points, cells = reader.read_points_cells()
            np.testing.assert_array_equal(points, X[k].reshape(-1, 3))
            quads = cells[0].data
            assert cells[0].type == "quad" and quads.shape == (n_theta * (n_z - 1), 4)
            # closed around the circumference: every node is in exactly 2 or 4 quads
            counts = np.bincount(quads.ravel(), minlength=n_theta * n_z)
            assert set(counts.tolist()) == {2, 4}
            assert reader.read_data(k)[0] == shell["time"][k]


def test_not_a_results_file_is_refused(tmp_path):
    import h5py

    with h5py.File(tmp_path / "results.h5", "w") as f:
        f["x"] = 1
    with pytest.raises(InputError, match="results"):
        write_xdmf(tmp_path)
    with pytest.raises(InputError, match="results"):
        write_xdmf(tmp_path / "missing.h5")


def test_xdmf_command(tmp_path, capsys):
    from jaximplode.cli import main

    _results(tmp_path, GRIDS["1d"])
    assert main(["xdmf", str(tmp_path)]) == 0
    assert (tmp_path / "fields.xdmf").is_file()
    assert main(["xdmf", str(tmp_path / "nope.h5")]) == 2
    assert "results" in capsys.readouterr().err


def test_run_xdmf_writes_files_meshio_reads(tmp_path):
    from jaximplode.cli import main

    out = tmp_path / "sod"
    args = ["run", "sod", "--set", "grid.cells=40", "--quiet", "--out", str(out), "--xdmf"]
    assert main(args) == 0
    import h5py

    with h5py.File(out / "results.h5") as f:
        p_last = np.asarray(f["fields/pressure"][-1])
    with meshio.xdmf.TimeSeriesReader(str(out / "fields.xdmf")) as reader:
        reader.read_points_cells()
        _, pdata, _ = reader.read_data(reader.num_steps - 1)
    np.testing.assert_array_equal(pdata["pressure"], p_last)
    # a rerun with --overwrite clears the ParaView files of the run before
    assert main(args[:-1] + ["--overwrite"]) == 0
    assert not (out / "fields.xdmf").exists()
