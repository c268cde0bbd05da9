"""Built-in case kinds and cases (host side). Importing this package registers them."""

from . import fluid_cases as fluid_cases
from . import fluid_kind as fluid_kind
from . import implosion_cases as implosion_cases
from . import implosion_kind as implosion_kind
from . import shell_cases as shell_cases
from .registry import CASES as CASES
from .registry import KINDS as KINDS
