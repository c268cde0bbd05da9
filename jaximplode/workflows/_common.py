"""Host-side pieces the workflows share: dotted keys of scalar ``Params`` leaves, the
resolution of an ``implosion`` case, the subcommands' common arguments and figure output.

Nothing here is traced except :func:`with_leaves` (``eqx.tree_at`` on a pytree).
"""

from __future__ import annotations

import copy
import pathlib

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..errors import InputError

__all__ = ["get_leaf", "with_leaves", "check_keys", "implosion_case", "command_parser"]
__all__ += ["enable_x64", "save_figure"]


def get_leaf(tree, key: str):
    """The leaf of `tree` at the dotted path `key` (``"tube.thickness"``)."""
    obj = tree
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def with_leaves(base, keys, values):
    """`base` with the leaves at the dotted `keys` replaced by `values` (traced-safe)."""
    for key, v in zip(keys, values, strict=True):
        base = eqx.tree_at(lambda p, k=key: get_leaf(p, k), base, v)
    return base


def check_keys(base, keys, *, reserved=()) -> None:
    """Raise ``InputError`` (field ``params``) unless `keys` are distinct dotted paths of
    scalar array leaves of `base`, none of them a name in `reserved`."""
    if len(set(keys)) != len(keys) or not keys:
        raise InputError("params", list(keys), "one or more distinct dotted parameter keys")
    for key in keys:
        if key in reserved:
            raise InputError("params", key, "a Params leaf (not " + ", ".join(reserved) + ")")
        try:
            leaf = get_leaf(base, key)
        except AttributeError:
            raise InputError(
                "params", key, "dotted paths of scalar Params leaves, e.g. tube.thickness"
            ) from None
        if not eqx.is_array(leaf) or jnp.shape(leaf) != ():
            raise InputError("params", key, "a scalar leaf", hint=f"its shape is {np.shape(leaf)}")


def implosion_case(spec, sets=(), *, purpose: str, more_sets=()) -> dict:
    """The validated ``implosion`` case of `spec` (a built-in name, a TOML path or a case
    dict, copied) with the ``KEY=VALUE`` overrides `sets` then `more_sets` applied; any
    other kind raises ``InputError`` whose accepted text ends with `purpose`."""
    from ..cases import implosion_kind as IK
    from ..config import apply_overrides, check_unknown_keys, get_kind, load_case

    if isinstance(spec, dict):
        case = copy.deepcopy(spec)
    elif isinstance(spec, str | pathlib.Path):
        case = load_case(str(spec))
    else:
        raise InputError("case", type(spec).__name__, "a case name, TOML path or dict")
    apply_overrides(case, list(sets))
    apply_overrides(case, list(more_sets))
    kind = get_kind(case.get("kind"))
    if kind.name != "implosion":
        raise InputError("kind", kind.name, f'"implosion" ({purpose})')
    check_unknown_keys(case, kind)
    IK.validate(case)
    return case


def command_parser(sub, name: str, *, help: str, description: str, files: str, **texts):
    """A subparser ``name`` of `sub` with the arguments every workflow takes: ``CASE``,
    ``--set``, ``--dtype``, ``--out``, ``--quiet`` and ``--overwrite`` (which replaces
    `files`, the command's own outputs, in DIR). `texts` may set ``dtype`` (the default
    precision, ``"float64"`` unless given), ``out`` (the default folder's text), ``epilog``,
    ``case`` (CASE's help) and ``set`` (appended to ``--set``'s help)."""
    from ..cli import SET_HELP

    dtype = texts.get("dtype", "float64")
    p = sub.add_parser(
        name,
        help=help,
        description=description,
        epilog=texts.get("epilog", "Exit status: 0 done; 2 invalid input; 3 unphysical."),
    )
    case_help = texts.get("case", "a built-in case name or a TOML case file")
    p.add_argument("case", metavar="CASE", help=case_help)
    set_help = SET_HELP + texts.get("set", "")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], help=set_help)
    p.add_argument(
        "--dtype",
        choices=("float32", "float64"),
        default=dtype,
        help=f"floating-point precision of the model (default: {dtype})",
    )
    out = texts.get("out", f"runs/<case>-{name}")
    p.add_argument("--out", metavar="DIR", help=f"output folder (default: {out})")
    p.add_argument("--quiet", action="store_true", help="print nothing but warnings and errors")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help=f"replace the {files} of an earlier {name} in DIR (other files are left alone)",
    )
    return p


def enable_x64(dtype: str) -> None:
    """Turn ``jax_enable_x64`` on for a float64 command: a user-level choice made by the
    command line, never by the library."""
    if dtype == "float64":
        import jax

        jax.config.update("jax_enable_x64", True)


def save_figure(fig, path, *, dpi: int = 120) -> pathlib.Path:
    """Write the matplotlib `fig` (drawn on the Agg canvas, no pyplot state) to `path` as
    PNG, atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ..io import atomic_path

    FigureCanvasAgg(fig)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return pathlib.Path(path)
