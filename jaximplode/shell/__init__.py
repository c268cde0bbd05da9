"""The Lagrangian elastic–plastic thin shell of a sealed cylinder (structure only).

- :mod:`~jaximplode.shell.material`: ``MAT_003`` plane-stress J2 material.
- :mod:`~jaximplode.shell.model`: rotation-free Kirchhoff shell on a (theta, z) grid, rigid
  caps, exact enclosed volume, gas; plane-strain ring as ``n_z = 1``.
- :mod:`~jaximplode.shell.vectors`: vector kernels (products, norms, point-segment and
  point-triangle distances).
- :mod:`~jaximplode.shell.contact`: penalty self-contact, fold guards, contact exclusions.
- :mod:`~jaximplode.shell.builders`: ``make_cylinder`` and ``make_ring`` (imperfections,
  reference metrics, masses).
- :mod:`~jaximplode.shell.dynamics`: explicit central differences, loads, energy histories.
- :mod:`~jaximplode.shell.buckling`: linear buckling / vibration eigenvalues, closed forms.
- :mod:`~jaximplode.shell.collapse`: dynamic-relaxation collapse-pressure predictor.
- :mod:`~jaximplode.shell.static`: static (Newton, volume-controlled) collapse predictor with
  direct-differentiation design sensitivities.
"""

from jaximplode.shell.buckling import (
    buckling_mode as buckling_mode,
)
from jaximplode.shell.buckling import (
    cylinder_breathing_frequency as cylinder_breathing_frequency,
)
from jaximplode.shell.buckling import (
    fourier_basis as fourier_basis,
)
from jaximplode.shell.buckling import (
    linear_buckling as linear_buckling,
)
from jaximplode.shell.buckling import (
    linear_buckling_pressure as linear_buckling_pressure,
)
from jaximplode.shell.buckling import (
    modal_frequencies as modal_frequencies,
)
from jaximplode.shell.buckling import (
    ring_buckling_pressure as ring_buckling_pressure,
)
from jaximplode.shell.buckling import (
    ring_flexural_frequency as ring_flexural_frequency,
)
from jaximplode.shell.buckling import (
    von_mises_minimum as von_mises_minimum,
)
from jaximplode.shell.buckling import (
    von_mises_pressure as von_mises_pressure,
)
from jaximplode.shell.builders import (
    make_cylinder as make_cylinder,
)
from jaximplode.shell.builders import (
    make_ring as make_ring,
)
from jaximplode.shell.collapse import (
    CollapseResult as CollapseResult,
)
from jaximplode.shell.collapse import (
    RampSettings as RampSettings,
)
from jaximplode.shell.collapse import (
    lobe_count as lobe_count,
)
from jaximplode.shell.collapse import (
    lobe_spectrum as lobe_spectrum,
)
from jaximplode.shell.collapse import (
    peak_pressure as peak_pressure,
)
from jaximplode.shell.collapse import (
    predict_collapse as predict_collapse,
)
from jaximplode.shell.collapse import (
    ramp_load as ramp_load,
)
from jaximplode.shell.collapse import (
    ramp_settings as ramp_settings,
)
from jaximplode.shell.dynamics import (
    AbstractLoad as AbstractLoad,
)
from jaximplode.shell.dynamics import (
    PressureField as PressureField,
)
from jaximplode.shell.dynamics import (
    PressureRamp as PressureRamp,
)
from jaximplode.shell.dynamics import (
    ShellState as ShellState,
)
from jaximplode.shell.dynamics import (
    VolumeControl as VolumeControl,
)
from jaximplode.shell.dynamics import (
    init_state as init_state,
)
from jaximplode.shell.dynamics import (
    kinetic_energy as kinetic_energy,
)
from jaximplode.shell.dynamics import (
    peak_state as peak_state,
)
from jaximplode.shell.dynamics import (
    simulate as simulate,
)
from jaximplode.shell.dynamics import (
    step as step,
)
from jaximplode.shell.enclosure import (
    air_mass_change as air_mass_change,
)
from jaximplode.shell.material import (
    AbstractShellMaterial as AbstractShellMaterial,
)
from jaximplode.shell.material import (
    J2PlaneStress as J2PlaneStress,
)
from jaximplode.shell.material import (
    PlasticState as PlasticState,
)
from jaximplode.shell.material import (
    aluminium_6061_t6 as aluminium_6061_t6,
)
from jaximplode.shell.material import (
    titanium_6al4v as titanium_6al4v,
)
from jaximplode.shell.model import (
    ShellModel as ShellModel,
)
from jaximplode.shell.static import (
    StaticSettings as StaticSettings,
)
from jaximplode.shell.static import (
    predict_collapse_static as predict_collapse_static,
)
