"""Small builders shared by the fluid tests (float64 is on, see tests/conftest.py)."""

from __future__ import annotations

import copy

import jax.numpy as jnp

from jaximplode.cases.fluid_kind import build
from jaximplode.config import load_case


def case(name, **sets):
    """A built-in case with nested overrides given as ``section={key: value}``."""
    c = copy.deepcopy(load_case(name))
    for sec, vals in sets.items():
        if sec in ("materials", "sensors", "regions"):
            c[sec] = vals
        elif isinstance(vals, dict) and isinstance(c.get(sec), dict):
            for k, v in vals.items():
                if isinstance(v, dict) and isinstance(c[sec].get(k), dict):
                    c[sec][k].update(v)
                else:
                    c[sec][k] = v
        else:
            c[sec] = vals
    return c


def built(c, dtype="float64"):
    return build(c, dtype)


def run_to(solver, U0, t1, sensors=None, block=200):
    from jaximplode.fluid.diagnostics import Sensors
    from jaximplode.simulate import run_host

    sensors = sensors if sensors is not None else Sensors(jnp.zeros((0, solver.grid.ndim)))
    st, hist, snaps = run_host(solver, solver.init(U0), t1=t1, sensors=sensors, block_steps=block)
    return st, hist
