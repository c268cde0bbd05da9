"""The ``shell`` case kind: defaults, registry, bad input named by field, a quick collapse."""

import copy

import pytest

from jaximplode.cases.registry import CASES, KINDS
from jaximplode.cases.shell_cases import SHELL_DEFAULTS, build_model, validate, with_overrides
from jaximplode.errors import InputError


def _case(**sections):
    c = copy.deepcopy(SHELL_DEFAULTS)
    for sec, vals in sections.items():
        c[sec].update(vals)
    return c


def test_registered():
    assert "shell" in KINDS and KINDS["shell"].collapse is not None
    assert CASES["specimen"].kind == "shell"
    spec = with_overrides(CASES["specimen"].overrides)
    validate(spec)
    assert spec["imperfections"]["eccentricity"] == 0.0253
    m = build_model(spec)
    assert m.n_theta == SHELL_DEFAULTS["mesh"]["n_theta"]


@pytest.mark.parametrize(
    "sections,field",
    [
        ({"tube": {"thickness": 0.0}}, "tube.thickness"),
        ({"tube": {"thickness": -1e-3}}, "tube.thickness"),
        ({"material": {"nu": 0.5}}, "material.nu"),
        ({"material": {"nu": -1.2}}, "material.nu"),
        ({"material": {"yield_stress": -1.0}}, "material.yield_stress"),
        ({"material": {"tangent_modulus": 80e9}}, "material.tangent_modulus"),
        ({"imperfections": {"ovality": 1.2}}, "imperfections.ovality"),
        ({"imperfections": {"ovality": 0.9}}, "imperfections.ovality"),
        (
            {"imperfections": {"modes": [{"n": 6, "m": 1, "amplitude": 0.008, "phase": 0.0}]}},
            "imperfections.modes",
        ),
        ({"imperfections": {"eccentricity": 1.0}}, "imperfections.eccentricity"),
        ({"mesh": {"n_theta": 12}}, "mesh.n_theta"),
        (
            {"imperfections": {"modes": [{"n": 5, "m": 1, "amplitude": 1e-5}]}},
            "mesh.n_theta",
        ),
        ({"ends": {"condition": "glued"}}, "ends.condition"),
    ],
)
def test_bad_input_names_the_field(sections, field):
    with pytest.raises(InputError) as e:
        validate(_case(**sections))
    assert e.value.field == field
    assert field in str(e.value)


def test_thick_wall_warns():
    with pytest.warns(UserWarning, match="tube.thickness"):
        validate(_case(tube={"thickness": 0.003}))


@pytest.mark.slow  # slow, to keep CI in time
def test_quick_collapse_dict():
    """A coarse, fast run of the whole kind: the JSON fields exist and make sense."""
    case = _case(
        tube={"outer_diameter": 0.0254, "thickness": 0.001, "length": 0.127},
        imperfections={"ovality": 0.002},
        mesh={"n_theta": 24, "n_z": 7},
        solver={"slow_periods": 6.0, "linear_buckling": False},
    )
    # n_theta = 24 resolves von Mises' n = 2 or 3 for this tube
    out = KINDS["shell"].collapse(case)
    for k in ("collapse_pressure_Pa", "lobes", "buckling_pressure_linear_Pa", "wall_time_s"):
        assert k in out
    assert 0.3 * out["von_mises_pressure_Pa"] < out["collapse_pressure_Pa"]
    assert out["collapse_pressure_Pa"] < 1.3 * out["von_mises_pressure_Pa"]
    assert out["lobes"] >= 2
