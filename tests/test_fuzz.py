"""Property-based fuzzing of case loading and validation (hypothesis).

Every built-in case is mutated (a value's type, its sign, NaN and inf, huge and tiny values,
a key removed or an unknown key added, the geometry made inconsistent) and sent through the
path a case file or a ``--set`` takes: ``config`` resolves it against its kind's defaults,
checks unknown keys, then the kind's ``validate`` runs, in process. Each input must either
validate or raise ``InputError`` whose field is a real dotted field of the case; any other
exception, or an example running past its time budget, fails the test.

CI runs a fixed-seed sample (``test_fuzz_validation``); ``test_fuzz_validation_long`` is a
longer randomised run (``-m slow``). Both record what each mutation class got in
``OUTCOMES``, printed at the end of the module (``pytest -s``).
"""

from __future__ import annotations

import collections
import copy
import math
import re
import signal
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jaximplode.cases  # noqa: F401  (registers the built-in cases)
from jaximplode.cases.registry import CASES, KINDS
from jaximplode.config import apply_overrides, check_unknown_keys, load_case, resolve_case
from jaximplode.errors import InputError

NAMES = sorted(CASES)
CLASSES = ("type", "sign", "nonfinite", "huge", "tiny", "missing", "unknown", "geometry")
# Wall-clock budget of one example (s): validation takes milliseconds once warm, but the
# first example of a kind imports its modules and JAX compiles the small array operations
# of its grid builder (seconds on a loaded machine); a hang still fails.
EXAMPLE_BUDGET_S = 60.0

OUTCOMES: collections.Counter = collections.Counter()


def _leaves(value, parts=()):
    """``(path parts, value)`` of every leaf and table below `value` (lists indexed)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield (*parts, k), v
            yield from _leaves(v, (*parts, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield (*parts, i), v
            yield from _leaves(v, (*parts, i))


def _dotted(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _paths(*trees) -> set[str]:
    out = set()
    for tree in trees:
        for parts, _ in _leaves(tree):
            out.add(_dotted(parts))
    return out


def _real_field(field: str, known: set[str]) -> bool:
    """Whether `field` (maybe a comma-separated list) names paths of the case: the path
    itself, or a key of a table or item of a list that exists there."""
    for f in field.split(", "):
        parent = re.sub(r"(\.[^.\[\]]+|\[\d+\])$", "", f)
        if f in known or parent in known or f in ("kind", "name", "case"):
            continue
        return False
    return True


def _get(tree, parts):
    for p in parts:
        tree = tree[p]
    return tree


def _content(name):
    case = load_case(name)
    kind = case.pop("kind")
    case.pop("name")
    return kind, case


def _geometry_mutation(kind, case, factor):
    """Make the geometry inconsistent: move something outside where it must lie."""
    if kind == "fluid":
        axes = [a for a in ("x", "y", "z", "r") if case["grid"][a]["points"]]
        span = max(max(case["grid"][a]["points"]) for a in axes)
        moved = False
        for reg in case["regions"]:
            for k in ("lo", "hi", "centre"):
                if k in reg:
                    reg[k] = [x + factor * span for x in reg[k]]
                    moved = True
        for s in case["sensors"]:
            case["sensors"][s] = [x + factor * span for x in case["sensors"][s]]
            moved = True
        if not moved:
            case["grid"][axes[0]]["points"] = list(reversed(case["grid"][axes[0]]["points"]))
        return
    tube = case["tube"]
    if factor > 0:
        tube["thickness"] = tube["outer_diameter"] * min(factor, 10.0)  # thicker than R
    else:
        tube["outer_diameter"] = tube["thickness"] * 1.5
    if kind == "implosion":
        st_ = case["setup"]
        st_["mid_height"] = st_["confinement_length"] * (1 + abs(factor))
        st_["confinement_inner_diameter"] = tube["outer_diameter"] * 0.5


def _mutate(data, name):
    """A mutated case of `name`: ``(kind, content, route, class, path)``."""
    kind, case = _content(name)
    cls = data.draw(st.sampled_from(CLASSES), label="class")
    leaves = [p for p, v in _leaves(case) if p and p[0] != "description"]
    parts = data.draw(st.sampled_from(leaves), label="path")
    parent, key = _get(case, parts[:-1]), parts[-1]
    old = parent[key]
    number = isinstance(old, int | float) and not isinstance(old, bool)
    if cls == "type":
        parent[key] = data.draw(
            st.sampled_from(["abc", True, [1.0, "x"], {"a": 1}, 7, 2.5, [], {}]), label="value"
        )
    elif cls == "sign":
        parent[key] = -old if number and old else data.draw(st.sampled_from([-1, -1.0, 0, 0.0]))
    elif cls == "nonfinite":
        parent[key] = data.draw(st.sampled_from([math.nan, math.inf, -math.inf]), label="value")
    elif cls == "huge":
        big = data.draw(st.sampled_from([1e9, 1e30, 1e300, 2**62]), label="value")
        parent[key] = old * big if number and old else big
    elif cls == "tiny":
        tiny = data.draw(st.sampled_from([1e-9, 1e-30, 1e-300, 5e-324]), label="value")
        parent[key] = old * tiny if number else tiny
    elif cls == "missing":
        if isinstance(parent, dict):
            del parent[key]
        else:
            parent.pop(key)
    elif cls == "unknown":
        new = data.draw(st.sampled_from(["bogus", "cfll", "thickness_", "E_"]), label="key")
        if isinstance(parent, dict):
            parent[new] = 1.0
            parts = (*parts[:-1], new)
        else:
            case[new] = 1.0
            parent, parts = case, (new,)
    else:
        _geometry_mutation(kind, case, data.draw(st.sampled_from([-3.0, 2.0, 1e6])))
    route = "set" if isinstance(parent, dict) and cls not in ("missing", "geometry") else "file"
    if route == "set" and data.draw(st.booleans(), label="as a file"):
        route = "file"
    return kind, case, route, cls, parts


def _toml_literal(value) -> str:
    import tomli_w

    return tomli_w.dumps({"v": value}).strip()[len("v = ") :]


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout(f"an example ran past {EXAMPLE_BUDGET_S} s")


def _check_one(data):
    name = data.draw(st.sampled_from(NAMES), label="case")
    kind_name, content, route, cls, parts = _mutate(data, name)
    kind = KINDS[kind_name]
    base = load_case(name)
    known = _paths(base, content, kind.defaults)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, EXAMPLE_BUDGET_S)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # thick-wall warnings are expected
            if route == "set":
                value = _get(content, parts)
                case = copy.deepcopy(base)
                apply_overrides(case, [f"{_dotted(parts)}={_toml_literal(value)}"])
            else:
                case = resolve_case(kind, None, copy.deepcopy(content))
                case["name"] = name
            check_unknown_keys(case, kind)
            kind.validate(case)
        OUTCOMES[(cls, "valid")] += 1
    except InputError as exc:
        OUTCOMES[(cls, "InputError")] += 1
        assert _real_field(exc.field, known | _paths(case if route == "set" else content)), (
            f"{name}: {cls} at {_dotted(parts)} gave an InputError naming {exc.field!r}: {exc}"
        )
        assert "np.float" not in str(exc), str(exc)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    if OUTCOMES:
        total = sum(OUTCOMES.values())
        print(f"\nfuzzed inputs: {total}")
        for cls in CLASSES:
            got = {o: n for (c, o), n in sorted(OUTCOMES.items()) if c == cls}
            print(f"  {cls:10s} {got}")


_COMMON = dict(
    deadline=None,  # the per-example budget is the alarm above (a hang cannot end itself)
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)


@settings(max_examples=120, derandomize=True, **_COMMON)
@given(st.data())
def test_fuzz_validation(data):
    """Fixed seed, a few hundred mutations: validate or a named InputError, nothing else."""
    _check_one(data)


@pytest.mark.slow
@settings(max_examples=5000, **_COMMON)
@given(st.data())
def test_fuzz_validation_long(data):
    """The randomised long run of the same property."""
    _check_one(data)
