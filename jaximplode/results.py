"""Result codes carried through traced code; raised (if asked) only at the host boundary."""

from __future__ import annotations

OK = 0
NAN = 1
NEGATIVE_DENSITY = 2
VOLUME_FRACTION = 3
CFL_VIOLATION = 4
TIME_STEP_COLLAPSE = 5
MAX_STEPS = 6
SHELL_INVALID = 7
STALLED = 8
INTERRUPTED = 9

MESSAGES = {
    OK: "ok",
    NAN: "non-finite value (NaN or Inf) in the fluid state",
    NEGATIVE_DENSITY: "non-positive density",
    VOLUME_FRACTION: "volume fraction outside [0, 1]",
    CFL_VIOLATION: "CFL number above 1 with the prescribed time step",
    TIME_STEP_COLLAPSE: "time step collapsed below dt_min",
    MAX_STEPS: "max_steps reached before t1",
    SHELL_INVALID: "non-finite shell node positions (NaN or Inf)",
    # a step short of its end time that did not advance the time: a zero or non-finite
    # stable step (e.g. a NaN sound speed in a state whose conserved values are finite)
    STALLED: "the time step no longer advances the time before t1",
    INTERRUPTED: "interrupted (Ctrl-C) before t1",
}
