"""The energy figure (``energy.png``) and the energy balance of an implosion run.

**The balance** (:func:`balance`; ``docs/method/coupling.md``): the work the loading does on
the water through the domain's open faces (and the vessel's on an elastic confinement), W,
equals the water's energy change (kinetic and internal), the shell's strain, kinetic,
plastic and contact energy changes, the kinetic energy of the water's flow round the lobes
(the added mass the axisymmetric grid does not resolve), the enclosed air's internal energy
change and an elastic confinement's energy; the residual is W less their sum, shown
relative to the largest |W|. Each term is its change from the start of the dynamic run (the
shell starts loaded, with strain energy).

Panels: the terms (J); the residual (% of max |W|); and, apart, what is not conserved: the
mid-section's least and greatest node radius (mm). A fluid run draws its kinetic, internal
and total energy changes, and the relative change of each material's mass and of the total
energy (constant while nothing crosses the domain's faces).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ._common import time_unit

# the shell's side of the ledger (RunOutput.energy names) and their plain names
SHELL_TERMS = (
    ("shell_strain", "shell strain energy"),
    ("shell_kinetic", "shell kinetic energy"),
    ("shell_plastic", "plastic dissipation"),
    ("contact", "wall contact energy"),
    ("fluid_kinetic_lobes", "water kinetic, flow round the lobes"),
)
# the balance's residual is drawn against this band (the project's energy-balance target)
TARGET = 0.03


def _a(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def is_implosion(energy: dict, totals: dict) -> bool:
    """Whether the histories hold an implosion run's ledger."""
    need = {"external_work", "air_internal", "fluid_kinetic"} | {k for k, _ in SHELL_TERMS}
    return need <= set(energy) and "energy" in totals


def balance(energy: dict, totals: dict) -> tuple[dict, np.ndarray, float]:
    """The energy balance of an implosion run's ``energy`` and ``totals`` histories.

    **Returns:** ``(terms, residual, scale)``: `terms` plain name -> ``(nt,)`` J, the
    loading work first, each term's change from the start; `residual` ``(nt,)`` J, the sum of
    the terms after the first less the loading work; `scale` (J), the largest |loading
    work| (1 when it is 0).
    """
    W = _a(energy["external_work"])
    E = _a(totals["energy"])
    K = _a(energy["fluid_kinetic"])
    terms = {"loading work": W}
    terms["water kinetic energy"] = K - K[0]
    terms["water internal energy"] = (E - E[0]) - (K - K[0])
    for key, name in SHELL_TERMS:
        h = _a(energy[key])
        terms[name] = h - h[0]
    air = _a(energy["air_internal"])
    terms["enclosed air, internal energy"] = air - air[0]
    if "confinement" in energy:  # an elastic confinement's wall and the water in its swell
        terms["confinement wall and swell"] = _a(energy["confinement"])
    residual = sum(list(terms.values())[1:]) - W
    scale = float(np.max(np.abs(W))) if W.size else 0.0
    return terms, residual, scale if scale > 0 else 1.0


def _implosion(fig, out, tf):
    t = np.asarray(out.time, dtype=np.float64) * tf
    terms, residual, scale = balance(out.energy, out.totals)
    has_diag = "r_min" in out.totals and "r_max" in out.totals
    ratios = [3, 1.4] + ([1.4] if has_diag else [])
    axes = fig.subplots(len(ratios), 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    ax = axes[0]
    styles = ["-", "--", "-.", ":"]
    for i, (name, h) in enumerate(terms.items()):
        kw = (
            dict(color="k", lw=1.8)
            if i == 0
            else dict(color=f"C{i % 10}", ls=styles[i // 10], lw=1.1)
        )
        ax.plot(t, h, label=name, **kw)
    ax.plot(
        t,
        residual + terms["loading work"],
        color="0.5",
        lw=0.9,
        ls=":",
        label="sum of the terms after the loading work",
    )
    ax.set_ylabel("energy change (J)")
    ax.set_title("Energy balance: the loading's work and where it went")
    ax.legend(fontsize=7, ncol=2, loc="upper left", framealpha=0.85)
    ax = axes[1]
    ax.plot(t, 100 * residual / scale, color="C3", lw=1.1, gid="residual")
    worst = float(np.max(np.abs(residual))) / scale
    if worst > TARGET / 3:  # the target band, where it does not flatten the residual
        for s in (1, -1):
            ax.axhline(100 * s * TARGET, color="0.5", ls="--", lw=0.7)
    ax.set_ylabel("residual (% of max |W|)")
    ax.set_title(
        f"balance residual (sum of the terms − W): largest {100 * worst:.3g} % of max |W|"
        f" (target {100 * TARGET:.0f} %)",
        fontsize=9,
    )
    if has_diag:
        ax = axes[2]
        ax.plot(t, 1e3 * _a(out.totals["r_min"]), color="C0", lw=1.0, label="least node radius")
        ax.plot(t, 1e3 * _a(out.totals["r_max"]), color="C1", lw=1.0, label="greatest node radius")
        ax.set_ylabel("mid-section (mm)")
        ax.set_title("Diagnostics (not conserved): the shell's mid-section", fontsize=9)
        ax.legend(fontsize=7, loc="best")
    return axes


def _fluid(fig, out, tf):
    t = np.asarray(out.time, dtype=np.float64) * tf
    has_totals = "energy" in out.totals
    axes = fig.subplots(2 if has_totals else 1, 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    K = _a(out.energy.get("fluid_kinetic", np.zeros_like(t)))
    ax.plot(t, K - K[0], lw=1.2, label="kinetic energy")
    if has_totals:
        E = _a(out.totals["energy"])
        ax.plot(t, (E - E[0]) - (K - K[0]), lw=1.2, label="internal energy")
        ax.plot(t, E - E[0], color="k", lw=1.6, label="total energy")
    for name, h in out.energy.items():
        if name != "fluid_kinetic":
            h = _a(h)
            ax.plot(t, h - h[0], lw=1.0, label=name.replace("_", " "))
    ax.set_ylabel("energy change (J)")
    ax.set_title("Energies, change from the start")
    ax.legend(fontsize=8)
    if has_totals:
        ax = axes[1]
        keys = [k for k in out.totals if k.startswith("mass_")] + ["energy"]
        for k in keys:
            h = _a(out.totals[k])
            ref = np.abs(h[0]) if h.size and np.abs(h[0]) > 0 else 1.0
            name = "total energy" if k == "energy" else f"mass of {k[5:]}"
            ax.plot(t, (h - h[0]) / ref, lw=1.1, label=name)
        ax.set_ylabel("relative change")
        ax.set_title(
            "Mass and total energy (constant while nothing crosses the domain's faces)", fontsize=9
        )
        ax.legend(fontsize=8)
    return axes


def energy_figure(out) -> Figure | None:
    """The energy figure of `out` (a :class:`~jaximplode.output.RunOutput`); None without
    energy histories."""
    if not out.energy:
        return None
    implosion = is_implosion(out.energy, out.totals)
    fig = Figure(figsize=(8.5, 8.5 if implosion else 6.0), layout="constrained")
    tf, tu = time_unit(out.time)
    axes = _implosion(fig, out, tf) if implosion else _fluid(fig, out, tf)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(f"time from the start of the dynamic run ({tu})")
    return fig
