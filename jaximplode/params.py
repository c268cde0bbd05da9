"""Every physical input of an implosion run as one pytree of dynamic leaves.

:class:`Params` groups the tube, its material, its imperfections, its end caps, the gas
inside it, the water, the confinement, the loading and the sensors. Every number here is a
JAX array leaf: a design loop differentiates any of them (``jax.grad``, ``jax.jvp``), and a
sweep stacks them along a leading axis (``jax.vmap``). What fixes array shapes and the
compiled program (cell and node counts, the number of imperfection modes and their wave
numbers, end conditions, contact options, step counts) is not here: it is the static
:class:`~jaximplode.discretisation.Discretisation`.

Build one from a case with :meth:`Params.from_case` (the case's numbers, material zeros
replaced by the named library material's values, as ``jaximplode run`` does), and change a
leaf with ``eqx.tree_at``::

    p = Params.from_case(case)
    p = eqx.tree_at(lambda p: p.tube.thickness, p, 0.9e-3)

Units SI throughout (m, s, kg, Pa).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .eos import MieGruneisen

__all__ = [
    "Tube",
    "Material",
    "Imperfections",
    "Caps",
    "Gas",
    "Confinement",
    "Loading",
    "Params",
]


class Tube(eqx.Module):
    """The tube: `outer_diameter` D (m), mean wall `thickness` t (m), `length` L (m) between
    its end caps. The shell's mid-surface radius is ``(D - t) / 2``."""

    outer_diameter: jax.Array  # m
    thickness: jax.Array  # m, the mean wall
    length: jax.Array  # m, between the caps

    @property
    def radius(self) -> jax.Array:
        """The mid-surface radius (m)."""
        return 0.5 * (self.outer_diameter - self.thickness)


class Material(eqx.Module):
    """The wall's ``MAT_003`` plastic-kinematic material (see
    :class:`jaximplode.shell.J2PlaneStress`): `E` (Pa), `nu` (-), `rho` (kg/m^3),
    `yield_stress` (Pa), `tangent_modulus` (Pa), `beta` (-, 0 kinematic ... 1 isotropic),
    `cowper_symonds_C` (1/s) and `cowper_symonds_P` (-), which act only where the
    discretisation's ``rate_dependent`` is set."""

    E: jax.Array  # Pa
    nu: jax.Array  # -
    rho: jax.Array  # kg/m^3
    yield_stress: jax.Array  # Pa, initial
    tangent_modulus: jax.Array  # Pa, after yield
    beta: jax.Array  # -, hardening mix
    cowper_symonds_C: jax.Array  # 1/s
    cowper_symonds_P: jax.Array  # -


class Imperfections(eqx.Module):
    """The initial imperfections: `ovality` Delta0 = (a_max - a_min)/(a_max + a_min) (-, the
    mode ``Delta0 R cos 2 theta sin(pi z / L)``), `eccentricity` Xi0 (-, the wall
    ``t (1 + Xi0 cos theta)``), and the radial Fourier modes' `amplitudes` (m) and `phases`
    (rad), shape ``(n_modes,)``: ``A cos(n (theta - phase)) sin(m pi z / L)``, their wave
    numbers ``(n, m)`` being the discretisation's ``modes``."""

    ovality: jax.Array  # -, (a_max - a_min)/(a_max + a_min)
    eccentricity: jax.Array  # -, of the wall thickness
    amplitudes: jax.Array  # m, (n_modes,)
    phases: jax.Array  # rad, (n_modes,)


class Caps(eqx.Module):
    """The end caps: `mass` (kg) of each, lumped onto its end ring's axial motion."""

    mass: jax.Array  # kg, each cap


class Gas(eqx.Module):
    """The gas sealed inside the tube: initial `pressure` (Pa; 0 for none) and adiabatic
    exponent `gamma` (-)."""

    pressure: jax.Array  # Pa, initial
    gamma: jax.Array  # -, adiabatic exponent


class Confinement(eqx.Module):
    """The semi-confined set-up's tube closed at one end: `inner_diameter` (m), `length` (m,
    from its closed base to its open end), the implodable's `mid_height` (m, above the base),
    the open end's acoustic `end_correction` (m), and its wall's `wall_thickness` (m),
    `wall_E` (Pa), `wall_nu` (-) and `wall_rho` (kg/m^3), which act where the
    discretisation's ``confinement_wall`` is ``"elastic"``. Unused in the free field."""

    inner_diameter: jax.Array  # m
    length: jax.Array  # m, base to open end
    mid_height: jax.Array  # m, the tube's centre above the base
    end_correction: jax.Array  # m, the open end's
    wall_thickness: jax.Array  # m
    wall_E: jax.Array  # Pa
    wall_nu: jax.Array  # -
    wall_rho: jax.Array  # kg/m^3


class Loading(eqx.Module):
    """The trigger: the far-field pressure rises from the hold pressure by the fraction
    `trigger_overpressure` (-) over `trigger_time` (s)."""

    trigger_overpressure: jax.Array  # -, a fraction of the hold pressure
    trigger_time: jax.Array  # s, the rise time


class Params(eqx.Module):
    """All physical inputs of an implosion run (see the module docstring).

    **Fields:** `tube` (:class:`Tube`), `material` (:class:`Material`), `imperfections`
    (:class:`Imperfections`), `caps` (:class:`Caps`), `gas` (:class:`Gas`), `water` (the
    water's :class:`~jaximplode.MieGruneisen` EOS: its constants and cavitation cutoff
    ``p_cut``, Pa), `confinement` (:class:`Confinement`), `loading` (:class:`Loading`),
    `sensors` ``(n_sensors, 2)`` (m, the ``(r, z)`` positions in the fluid's frame, in the
    discretisation's ``sensor_names`` order).
    """

    tube: Tube
    material: Material
    imperfections: Imperfections
    caps: Caps
    gas: Gas
    water: MieGruneisen
    confinement: Confinement
    loading: Loading
    sensors: jax.Array  # m, (n_sensors, 2): (r, z)

    def astype(self, dtype) -> Params:
        """The same parameters as JAX arrays of `dtype` (``"float32"`` or ``"float64"``,
        the latter with x64 enabled): the form to trace, batch or differentiate."""
        return jax.tree.map(lambda v: jnp.asarray(v, dtype), self)

    @classmethod
    def from_case(cls, case: dict) -> Params:
        """The parameters of a validated ``shell`` or ``implosion`` case dict (host side:
        float64 numpy leaves; :meth:`astype` gives JAX arrays). A ``shell`` case has no
        water, confinement, loading or sensors: those take the ``implosion`` kind's
        defaults."""
        from .cases import implosion_kind as IK
        from .cases import shell_cases as SC
        from .cases.fluid_kind import build_material

        full = {k: case.get(k, v) for k, v in IK.IMPLOSION_DEFAULTS.items()}
        a = lambda v: np.asarray(v, np.float64)
        tb, imp, st, ld = full["tube"], full["imperfections"], full["setup"], full["loading"]
        mat = SC.resolved_material(full)
        modes = SC.imperfection_modes(full)
        water = build_material("water", full["water"])
        water = jax.tree.map(lambda v: a(v) if eqx.is_inexact_array(v) else v, water)
        sensors = IK.sensor_table(full) if "setup" in case else {}
        pos = np.asarray([sensors[n] for n in sensors], np.float64).reshape(-1, 2)
        return cls(
            tube=Tube(a(tb["outer_diameter"]), a(tb["thickness"]), a(tb["length"])),
            material=Material(
                a(mat["E"]),
                a(mat["nu"]),
                a(mat["rho"]),
                a(mat["yield_stress"]),
                a(mat["tangent_modulus"]),
                a(mat["beta"]),
                a(mat["cowper_symonds_C"] if mat["cowper_symonds_C"] > 0 else 1.0),
                a(mat["cowper_symonds_P"] if mat["cowper_symonds_C"] > 0 else 1.0),
            ),
            imperfections=Imperfections(
                a(imp["ovality"]),
                a(imp["eccentricity"]),
                a([m[2] for m in modes]).reshape(-1),
                a([m[3] for m in modes]).reshape(-1),
            ),
            caps=Caps(a(full["ends"].get("cap_mass", 0.0))),
            gas=Gas(a(full["load"]["internal_pressure"]), a(full["load"]["gas_gamma"])),
            water=water,
            confinement=Confinement(
                a(st["confinement_inner_diameter"]),
                a(st["confinement_length"]),
                a(st["mid_height"]),
                a(st.get("end_correction", 0.0)),
                a(st["confinement_thickness"]),
                a(st["confinement_E"]),
                a(st["confinement_nu"]),
                a(st["confinement_rho"]),
            ),
            loading=Loading(a(ld["trigger_overpressure"]), a(ld["trigger_time"])),
            sensors=a(pos),
        )
