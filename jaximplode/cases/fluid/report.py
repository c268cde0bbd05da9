"""The report of a fluid run: its histories, snapshots and summary as a
:class:`~jaximplode.output.RunOutput` (host side)."""

from __future__ import annotations

import jax
import numpy as np

from ...output import RunOutput


def sensor_summary(names, pressures, time, *, rise: bool = False) -> dict:
    """Each sensor's ``peak_pressure_NAME`` (Pa), ``peak_time_NAME`` (s) and
    ``min_pressure_NAME`` (Pa) of the host histories `pressures` ``(n_t, n_sensors)`` at
    `time` ``(n_t,)`` (s); with `rise` also ``peak_rise_NAME`` (Pa), the peak above the
    first sample."""
    out = {}
    for i, n in enumerate(names):
        p = pressures[:, i]
        j = int(np.argmax(p))
        out[f"peak_pressure_{n}"] = float(p[j])
        out[f"peak_time_{n}"] = float(time[j])
        out[f"min_pressure_{n}"] = float(np.min(p))
        if rise:
            out[f"peak_rise_{n}"] = float(p[j] - p[0])
    return out


def to_output(solver, sensors, state0, hist, snapshots, status, diagnosis) -> RunOutput:
    """The :class:`~jaximplode.output.RunOutput` of a fluid run: `hist` the reductions after
    the start (numpy), `snapshots` a list of ``(t (s), primitives)``."""
    from ...fluid.diagnostics import reductions

    m, g = solver.model, solver.grid
    r0 = jax.tree_util.tree_map(np.asarray, reductions(solver, state0.U, sensors))
    r0["t"] = np.asarray(state0.t)
    hist = hist or {k: v[None][:0] for k, v in r0.items()}
    H = {k: np.concatenate([np.asarray(r0[k])[None], hist[k]]) for k in r0}
    time = H["t"]
    sens = {
        n: (tuple(float(x) for x in np.asarray(sensors.positions[i])), H["sensors"][:, i])
        for i, n in enumerate(sensors.names)
    }
    totals = {f"mass_{n}": H["mass"][:, k] for k, n in enumerate(m.names)}
    axes = g.axis_names
    for a in range(m.nd):
        totals[f"momentum_{axes[a]}"] = H["momentum"][:, a]
    totals["energy"] = H["energy"]
    for k, n in enumerate(m.names):
        totals[f"volume_{n}"] = H["volume"][:, k]
    fields = {}
    if snapshots:
        ts = np.array([t for t, _ in snapshots])
        Q = np.stack([q for _, q in snapshots])
        nm, nd = m.nm, m.nd
        rho_k = Q[:, :nm]
        if nm > 1:
            last = 1.0 - np.sum(Q[:, m.i_alpha :], axis=1, keepdims=True)
            alpha = np.concatenate([Q[:, m.i_alpha :], last], axis=1)
        else:
            alpha = np.ones_like(rho_k)
        fields = {
            "time": ts,
            "coords": {axes[a]: np.asarray(g.centres(a)) for a in range(g.ndim)},
            "density": np.sum(alpha * rho_k, axis=1),
            "pressure": Q[:, m.i_E],
            "velocity": np.moveaxis(Q[:, m.i_mom : m.i_mom + nd], 1, -1),
            "volume_fraction": {n: alpha[:, k] for k, n in enumerate(m.names)},
        }
    summary = {
        "peak_fluid_speed": float(np.max(H["max_speed"])),
        "final_time": float(time[-1]),
        "steps": int(len(time) - 1),
    }
    summary.update(sensor_summary(sensors.names, H["sensors"], time))
    for k, n in enumerate(m.names):
        m0 = float(H["mass"][0, k])
        summary[f"mass_change_{n}"] = float((H["mass"][-1, k] - m0) / m0) if m0 else 0.0
    return RunOutput(
        status=status,
        time=time,
        sensors=sens,
        energy={"fluid_kinetic": H["fluid_kinetic"]},
        totals=totals,
        fields=fields,
        summary=summary,
        diagnosis=diagnosis,
    )
