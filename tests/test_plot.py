"""The plots (``jaximplode.plot``) on synthetic runs: each figure is written, the pulse's
markers sit at its features, the measurement is overlaid only for the experiment, the maps
share their scales, and the animation is a GIF of one frame per snapshot."""

import pathlib

import numpy as np
import pytest
from PIL import Image

from jaximplode.analysis import pulse_features
from jaximplode.cases.implosion.report import collapse_onset, contact_time
from jaximplode.io import write_results
from jaximplode.output import RunOutput
from jaximplode.plot import (
    EXPERIMENT,
    balance,
    case_measurement,
    energy_figure,
    fields_figure,
    make_plots,
    read_output,
    sensor_figure,
    write_animation,
)
from jaximplode.plot.__main__ import main as plot_main

DATA = pathlib.Path(__file__).parent / "analysis" / "data" / "experiment_coarse_sensor2.npz"
# the experiment's geometry as a resolved case holds it
EXPERIMENT_CASE = {
    "tube": {"outer_diameter": 0.0381, "length": 0.302, "thickness": 0.00087},
    "material": {"name": "Al6061-T6"},
    "setup": {
        "kind": "semi-confined",
        "confinement_inner_diameter": 0.178,
        "confinement_length": 1.27,
        "confinement_thickness": 0.0254,
        "mid_height": 0.305,
    },
}
PNG = b"\x89PNG\r\n\x1a\n"


def _record(n=None):
    """The coarse coupled experiment's sensor 2, its onset and contact (s), cut to `n`."""
    d = np.load(DATA)
    t, p = d["t"][:n], d["p"][:n]
    H = {"t": d["t"], "r_min": d["r_min"]}
    return t, p, collapse_onset(H, 0.5 * (0.0381 - 0.00087), 0.1), contact_time(H, 0.00087)


def _by_gid(fig, gid):
    return [a for ax in fig.axes for a in ax.get_children() if a.get_gid() == gid]


def _pulse_output(t, p, onset, contact, with_features=True):
    summary = {"collapse_time": onset}
    if with_features:
        summary.update(pulse_features(t, p, onset=onset, contact=contact).summary("sensor2"))
    return RunOutput("done", t, sensors={"sensor2": ((0.089, 0.305), p)}, summary=summary)


@pytest.mark.parametrize("with_features", [True, False])
def test_sensor_markers_sit_at_the_pulse_features(with_features):
    """From the summary, or computed where it lacks them (then without the contact time,
    so the spike is looked for from the onset)."""
    t, p, onset, contact = _record()
    out = _pulse_output(t, p, onset, contact, with_features)
    f = pulse_features(t, p, onset=onset, contact=contact if with_features else None)
    fig = sensor_figure(out, EXPERIMENT_CASE)
    for key in ("spike", "trough", "water_hammer"):
        e = getattr(f, key)
        assert e.found
        (line,) = _by_gid(fig, key)
        np.testing.assert_allclose(line.get_xdata(), [t[e.index] * 1e3], rtol=1e-12)
        np.testing.assert_allclose(line.get_ydata(), [e.value / 1e6], rtol=1e-12)
    (on,) = _by_gid(fig, "onset")
    assert on.get_xdata()[0] == pytest.approx(onset * 1e3)
    # the measurement: its window from the run's onset, its value
    (band,) = _by_gid(fig, "measured-window")
    a, b = band.get_x(), band.get_x() + band.get_width()
    assert a == pytest.approx((onset + 2.5e-3) * 1e3) and b == pytest.approx((onset + 4.0e-3) * 1e3)
    (bar,) = _by_gid(fig, "measured-value")
    assert bar.get_segments()[0][0][1] == pytest.approx(8.52)


def test_a_peak_past_the_records_end_is_not_marked(tmp_path):
    t, p, onset, contact = _record(int(np.searchsorted(np.load(DATA)["t"], 5.0e-3)))
    out = _pulse_output(t, p, onset, contact)
    assert out.summary["water_hammer_at_edge_sensor2"] == 1
    fig = sensor_figure(out, None)
    assert not _by_gid(fig, "water_hammer") and _by_gid(fig, "trough")
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any("first water-hammer peak: past the record's end" in s for s in labels)
    assert not _by_gid(fig, "measured-window")  # no case: no measurement


def test_the_measurement_belongs_to_the_experiments_geometry_only():
    assert case_measurement(EXPERIMENT_CASE) is EXPERIMENT
    thicker = {**EXPERIMENT_CASE, "tube": {**EXPERIMENT_CASE["tube"], "thickness": 0.001}}
    assert case_measurement(thicker) is EXPERIMENT  # the calibrated run
    other = {**EXPERIMENT_CASE, "setup": {**EXPERIMENT_CASE["setup"], "kind": "free-field"}}
    assert case_measurement(other) is None and case_measurement(None) is None
    wider = {
        **EXPERIMENT_CASE,
        "setup": {**EXPERIMENT_CASE["setup"], "confinement_inner_diameter": 0.25},
    }
    assert case_measurement(wider) is None


def _implosion_histories(nt=40):
    t = np.linspace(0.0, 4e-3, nt)
    s = np.sin(np.pi * t / 4e-3) ** 2
    energy = {
        "external_work": 10.0 * s,
        "fluid_kinetic": 3.0 * s,
        "shell_strain": 1.0 + 1.0 * s,
        "shell_kinetic": 0.5 * s,
        "shell_plastic": 4.0 * s,
        "contact": 0.1 * s,
        "fluid_kinetic_lobes": 0.2 * s,
        "air_internal": 0.3 + 0.1 * s,
        "fluid_work_on_shell": 6.0 * s,
    }
    totals = {  # the water's total energy: its kinetic energy and 1 J of compression
        "energy": 100.0 + 4.0 * s,
        "r_min": 0.018 * (1 - 0.9 * s),
        "r_max": 0.018 * (1 + 0.2 * s),
        "lobes_mid": np.full(nt, 2.0),
        "contact_force": 50.0 * s,
    }
    return t, energy, totals


def test_energy_balance_and_its_panels():
    t, energy, totals = _implosion_histories()
    terms, residual, scale = balance(energy, totals)
    # 4 (water) + 1 + 0.5 + 4 + 0.1 + 0.2 (shell) + 0.1 (air) = 9.9 of 10 J
    np.testing.assert_allclose(residual, -0.1 * (energy["external_work"] / 10.0), atol=1e-12)
    assert scale == pytest.approx(np.max(energy["external_work"]))
    assert terms["water internal energy"][-1] == pytest.approx(totals["energy"][-1] - 100 - 3 * 0)
    fig = energy_figure(RunOutput("done", t, energy=energy, totals=totals))
    (res,) = _by_gid(fig, "residual")
    np.testing.assert_allclose(res.get_ydata(), 100 * residual / scale)
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "plastic dissipation" in labels and "loading work" in labels
    # what is not conserved is drawn apart, and no panel calls anything conserved
    assert "not conserved" in fig.axes[2].get_title()
    assert not any("contact force" in s or "lobes" in s.split(",")[0] for s in labels)


def _axisymmetric_run(ns=5, with_shell=True):
    r = (np.arange(12) + 0.5) * 0.089 / 12
    z = np.linspace(0.005, 1.265, 80)
    R, Z = np.meshgrid(r, z, indexing="ij")
    times = np.linspace(0.0, 4e-3, ns)
    p = np.stack([3e6 + 1e6 * k * np.exp(-((Z - 0.305) ** 2) / 0.01) for k in range(ns)])
    inside = (R < 0.019) & (np.abs(Z - 0.305) < 0.151)
    phi = np.where(inside, 0.0, 1.0)[None].repeat(ns, 0)
    p = np.where(phi > 0, p, np.nan)
    fields = {
        "time": times,
        "coords": {"r": r, "z": z},
        "pressure": p,
        "density": np.full_like(p, 1000.0),
        "velocity": np.stack([p * 1e-6, -p * 1e-6], axis=-1),
        "volume_fraction": {"water": phi},
    }
    shell = None
    if with_shell:
        th = np.linspace(0, 2 * np.pi, 8, endpoint=False)[:, None]
        zr = np.linspace(0.154, 0.456, 5)[None, :]
        X = []
        for k in range(ns):
            rr = 0.0186 * (1 + 0.3 * k / ns * np.cos(2 * th)) + 0 * zr
            X.append(np.stack([rr * np.cos(th), rr * np.sin(th), zr + 0 * th], axis=-1))
        shell = {"time": times, "positions": np.stack(X), "thickness": np.array(8.7e-4)}
    sensors = {"sensor2": ((0.089, 0.305), np.linspace(3e6, 4e6, 20))}
    return RunOutput("done", np.linspace(0, 4e-3, 20), sensors=sensors, fields=fields, shell=shell)


def test_maps_share_scales_and_draw_the_geometry():
    out = _axisymmetric_run(ns=6)
    fig = fields_figure(out, EXPERIMENT_CASE)
    maps = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(maps) == 4 * 3  # four of the six times, three fields
    for ax in maps:
        assert ax.get_aspect() == 1.0  # equal axis scales
        # the confinement's wall (3 hatched patches) and the shell (4 lines: both sides)
        assert len(ax.patches) == 3 and len(ax.lines) >= 4 + 1
    for j in range(3):  # one colour scale per field, all times
        clims = {ax.collections[0].get_clim() for ax in maps[j::3]}
        assert len(clims) == 1
    # the long confinement is cut around the tube, from its closed base
    lo, hi = maps[0].get_xlim()
    assert lo < 0 and 0.456 < hi < 0.8


def test_animation_has_a_frame_per_snapshot(tmp_path):
    out = _axisymmetric_run(ns=4)
    path = write_animation(out, tmp_path / "a.gif", EXPERIMENT_CASE, dpi=40)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 4
    assert [p.name for p in tmp_path.iterdir()] == ["a.gif"]  # nothing left beside it


def test_make_plots_and_redraw_from_results(tmp_path):
    """A sod-sized 1D run: every figure and the animation, the case read from the folder's
    case.toml; then the same drawn again from results.h5 by ``python -m jaximplode.plot``."""
    x = (np.arange(40) + 0.5) / 40
    ns, nt = 3, 12
    rho = np.stack([np.where(x < 0.5 + 0.1 * k, 1.0, 0.125) for k in range(ns)])
    fields = {
        "time": np.linspace(0, 0.2, ns),
        "coords": {"x": x},
        "density": rho,
        "pressure": rho,
        "velocity": rho[..., None] * 0,
        "volume_fraction": {"gas": np.ones_like(rho)},
    }
    t = np.linspace(0, 0.2, nt)
    out = RunOutput(
        "done",
        t,
        sensors={"mid": ((0.5,), np.linspace(0.55, 0.3, nt))},
        energy={"fluid_kinetic": np.linspace(0, 0.07, nt)},
        totals={"mass_gas": np.full(nt, 0.56), "energy": np.full(nt, 1.4)},
        fields=fields,
    )
    (tmp_path / "case.toml").write_text('kind = "fluid"\nname = "sod"\n')
    written = make_plots(out, tmp_path, animate=True)
    names = ["pressure.png", "energy.png", "fields.png", "animation.gif"]
    assert [p.name for p in written] == names
    assert all(p.read_bytes()[:8] == PNG for p in written[:3])
    with Image.open(written[3]) as im:
        assert im.n_frames == ns
    write_results(
        tmp_path / "r" / "results.h5",
        out,
        case_toml="",
        dtype="float64",
        device="cpu",
        wall_time_s=1.0,
    )
    back, case = read_output(tmp_path / "r" / "results.h5")
    np.testing.assert_array_equal(back.sensors["mid"][1], out.sensors["mid"][1])
    assert plot_main([str(tmp_path / "r")]) == 0
    assert plot_main([str(tmp_path / "none")]) == 2  # no results there: an error, no figures
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == sorted(
        ["results.h5", "pressure.png", "energy.png", "fields.png"]
    )
