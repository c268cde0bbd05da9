"""mkdocs hook: pages generated from the code at build time, so that nothing is written twice.

Markers in a page's Markdown are replaced before it is rendered:

- ``<!-- case-fields KIND -->``: every field of the case kind ``KIND`` (``fluid``, ``shell``,
  ``implosion``) with its default, from the kind's own defaults dict
  (``jaximplode.config.get_kind(KIND).defaults``), and what the kind's validator accepts.
  The accepted column is found by probing: each scalar field of a built-in case of the kind
  is set in turn to out-of-range values (a negative number, zero, 1000, an unknown string) and the
  message of the ``InputError`` that names the field is shown.
  A field that no probe gets refused shows nothing there (it may still be checked later, at
  build time, or take any value).
- ``<!-- builtin-cases -->``: the built-in cases and their one-line descriptions.
- ``<!-- cli-help -->``: ``jaximplode COMMAND --help`` of every command.
- ``<!-- api-reference -->``: one mkdocstrings block per public name of
  ``jaximplode/__init__.py`` (the ``from .x import y as y`` re-exports).
"""

from __future__ import annotations

import ast
import copy
import html
import os
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
MARKER = re.compile(r"<!--\s*(case-fields|builtin-cases|cli-help|api-reference)\s*(\S*)\s*-->")
# the built-in cases each kind's fields are probed on (their set-up decides which checks run)
PROBE_CASES = {
    "fluid": ("sod",),
    "shell": ("specimen",),
    "implosion": ("experiment", "free-field"),
}
_cache: dict = {}


def _leaves(d: dict, parts=()):
    for key, value in d.items():
        here = (*parts, key)
        if isinstance(value, dict) and value:
            yield from _leaves(value, here)
        else:
            yield here, value


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, dict):
        return "{}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _probes(default):
    if isinstance(default, bool):
        return ()
    # no huge values: the fluid kind's validation is a build, and a huge cell count or length
    # would build a huge grid; the messages of the low probes state both bounds where there are
    if isinstance(default, int):
        return (-1, 0)
    if isinstance(default, float):
        return (-1e30, 0.0, 1e3)
    if isinstance(default, str):
        return ("not-a-choice",)
    return ()


def _set(case: dict, parts, value):
    d = case
    for k in parts[:-1]:
        d = d[k]
    d[parts[-1]] = value


def _accepted(kind_name: str, parts, default) -> list[str]:
    from jaximplode.config import get_kind, load_case
    from jaximplode.errors import InputError

    kind = get_kind(kind_name)
    field = ".".join(parts)
    found: list[str] = []
    for name in PROBE_CASES.get(kind_name, ()):
        base = load_case(name)
        for value in _probes(default):
            case = copy.deepcopy(base)
            _set(case, parts, value)
            try:
                kind.validate(case)
            except InputError as e:
                if e.field == field and e.accepted not in found:
                    found.append(str(e.accepted))
            except Exception:  # a probe the validator does not expect: no message to show
                pass
    return found


def _cell(text: str) -> str:
    return html.escape(text, quote=False).replace("|", "&#124;")


def _code(text: str) -> str:
    # entities are not decoded inside a code span: only the table's pipe is escaped
    return "`" + text.replace("|", "\\|") + "`"


def case_fields(kind_name: str) -> str:
    from jaximplode.config import get_kind

    kind = get_kind(kind_name)
    open_keys = set(kind.open_keys)
    rows = ["| field | default | accepted (the validator's message) |", "|---|---|---|"]
    for parts, default in _leaves(kind.defaults):
        field = ".".join(parts)
        if field in ("kind", "description"):
            continue
        if field in open_keys:
            note = "entries of your own (each checked by the validator)"
            rows.append(f"| `{field}` | {_code(_toml(default))} | {_cell(note)} |")
            continue
        acc = "; ".join(_accepted(kind_name, parts, default))
        if isinstance(default, bool):
            acc = "true or false"
        rows.append(f"| `{field}` | {_code(_toml(default))} | {_cell(acc)} |")
    cases = ", ".join(f"`{c}`" for c in PROBE_CASES.get(kind_name, ()))
    note = f"\nThe accepted ranges were probed on the built-in case(s) {cases}; where a bound "
    note += "depends on the tube or the grid, the number shown is that case's.\n"
    return "\n".join(rows) + "\n" + note


def builtin_cases() -> str:
    import jaximplode.cases  # noqa: F401  (registers the built-in cases)
    from jaximplode.cases.registry import CASES

    rows = ["| case | kind | description |", "|---|---|---|"]
    for name, case in CASES.items():
        rows.append(f"| `{name}` | `{case.kind}` | {_cell(case.description)} |")
    return "\n".join(rows) + "\n"


def cli_help() -> str:
    import argparse

    from jaximplode import cli

    os.environ.setdefault("COLUMNS", "100")
    parser = cli._parser()
    out = ["```text", "$ jaximplode --help", parser.format_help().rstrip(), "```", ""]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out += [f"### `jaximplode {name}`", "", "```text"]
                out += [f"$ jaximplode {name} --help", sub.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def public_names() -> list[str]:
    tree = ast.parse((ROOT / "jaximplode" / "__init__.py").read_text(encoding="utf-8"))
    names = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level >= 1:
            names += [a.asname for a in node.names if a.asname and a.asname == a.name]
    return names


def api_reference() -> str:
    blocks = []
    for name in public_names():
        blocks += [f"::: jaximplode.{name}", ""]
    return "\n".join(blocks)


def _render(what: str, arg: str) -> str:
    key = (what, arg)
    if key not in _cache:
        if what == "case-fields":
            _cache[key] = case_fields(arg)
        elif what == "builtin-cases":
            _cache[key] = builtin_cases()
        elif what == "cli-help":
            _cache[key] = cli_help()
        else:
            _cache[key] = api_reference()
    return _cache[key]


def on_page_markdown(markdown, page, config, files):
    return MARKER.sub(lambda m: _render(m.group(1), m.group(2)), markdown)
