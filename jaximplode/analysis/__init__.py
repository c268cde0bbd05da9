"""The implosion pulse's features: host-side readings of a sensor history
(:func:`pulse_features`) and their traced, differentiable counterparts
(:func:`pulse_measures` in the :class:`PulseWindows` of a nominal run)."""

from .measures import PulseMeasures as PulseMeasures
from .measures import PulseWindows as PulseWindows
from .measures import pulse_measures as pulse_measures
from .measures import pulse_windows as pulse_windows
from .measures import smooth_max as smooth_max
from .measures import smooth_time as smooth_time
from .measures import window_impulse as window_impulse
from .measures import window_max as window_max
from .pulse import Extremum as Extremum
from .pulse import PulseFeatures as PulseFeatures
from .pulse import impulse as impulse
from .pulse import pressure_onset as pressure_onset
from .pulse import pulse_features as pulse_features
