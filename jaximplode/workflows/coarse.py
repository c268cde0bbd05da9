"""Coarse overrides (``--set`` strings) of the built-in ``free-field`` case, for quick
looks, the notebooks and the tests: every compile is a minute or more on two cores, and
these keep each run itself to seconds.

- :data:`COARSE_FREE_FIELD`: the coupled specimen on 4.5 mm cells in a small domain, a
  16 x 9 shell, a light trigger, no self-contact (the design-gradient set-up of
  ``tests/coupling/test_gradients.py``).
- :data:`TINY_SWEEP`: a 22 x 89 grid around a 16 x 9 shell for 6 us (8 coupled steps).
- :data:`SHELL_ONLY`: the shell alone on a 16 x 5 mesh and a short predictor ramp
  (``solver.fast_periods=1``, ``solver.slow_periods=2``).
"""

__all__ = ["COARSE_FREE_FIELD", "TINY_SWEEP", "SHELL_ONLY"]

_MESH = ("mesh.n_theta=16", "mesh.n_z=9", "grid.cell_size=0.0045", "grid.ratio=1.08")
_NO_CONTACT = ("coupling.shell_substeps=3", "shell_contact.enabled=false")

COARSE_FREE_FIELD = _MESH + (
    "setup.domain_radius=0.15",
    "setup.domain_half_length=0.3",
    "loading.trigger_overpressure=0.05",
    *_NO_CONTACT,
)
TINY_SWEEP = _MESH + (
    "setup.domain_radius=0.1",
    "setup.domain_half_length=0.2",
    *_NO_CONTACT,
    "run.t_end=6e-6",
)
SHELL_ONLY = (
    "mesh.n_theta=16",
    "mesh.n_z=5",
    "shell_contact.enabled=false",
    "solver.fast_periods=1",
    "solver.slow_periods=2",
)
