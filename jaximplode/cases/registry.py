"""The registry of built-in cases (host side).

A case is a nested dict (the TOML case file, resolved against its kind's defaults). Each
*kind* of case (``fluid``, ``shell``, later ``implosion``) knows its defaults, how to validate
a case dict, and how to run it. Built-in cases are named dicts of that kind.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable


@dataclasses.dataclass(frozen=True)
class CaseKind:
    """How to run one kind of case.

    **Fields:**

    - `name`: the value of the case's top-level ``kind`` key.
    - `defaults`: the full nested default case dict; any key not in it is an unknown key.
    - `run`: ``run(case: dict, *, dtype: str, progress: bool) -> RunOutput``, or ``None``.
    - `collapse`: ``collapse(case: dict) -> dict`` (structure-only prediction), or ``None``.
    - `validate`: ``validate(case: dict) -> None``, raises ``InputError`` before any compile.
    - `open_keys`: dotted paths of tables whose keys are free (e.g. ``"materials"``,
      ``"sensors"``), checked by `validate` rather than against `defaults`.
    """

    name: str
    defaults: dict
    run: Callable | None = None
    collapse: Callable | None = None
    validate: Callable | None = None
    open_keys: tuple = ()


@dataclasses.dataclass(frozen=True)
class BuiltinCase:
    name: str
    description: str
    kind: str
    overrides: dict


KINDS: dict[str, CaseKind] = {}
CASES: dict[str, BuiltinCase] = {}


def register_kind(kind: CaseKind) -> CaseKind:
    KINDS[kind.name] = kind
    return kind


def register_case(case: BuiltinCase) -> BuiltinCase:
    CASES[case.name] = case
    return case
