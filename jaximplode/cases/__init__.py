"""Built-in case kinds and cases (host side). Importing this package registers them."""

from . import fluid_cases as fluid_cases
from . import fluid_kind as fluid_kind
from .registry import CASES as CASES
from .registry import KINDS as KINDS

try:  # the shell kind is optional while it is being built
    from . import shell_cases as shell_cases
except ImportError as _exc:  # pragma: no cover
    if "shell_cases" not in str(_exc):
        raise
