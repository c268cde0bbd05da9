"""Bad input gets an InputError naming the field, before any compile."""

import pytest

from jaximplode.cli import main
from jaximplode.errors import InputError
from jaximplode.grid import progressive_nodes
from tests.fluid.helpers import built, case


@pytest.mark.parametrize(
    "args, field",
    [
        (([0.0, 1.0, 0.5], [4, 4], [1.0, 1.0]), "grid.points"),
        (([0.0, 1.0], [0], [1.0]), "grid.cells[0]"),
        (([0.0, 1.0], [4], [0.0]), "grid.ratios[0]"),
        (([0.0, 1.0], [4], [-1.0]), "grid.ratios[0]"),
    ],
)
def test_bad_grids(args, field):
    with pytest.raises(InputError) as e:
        progressive_nodes(*args)
    assert e.value.field == field


@pytest.mark.parametrize(
    "sets, field",
    [
        ({"numerics": {"cfl": 0.0}}, "numerics.cfl"),
        ({"numerics": {"cfl": 1.5}}, "numerics.cfl"),
        ({"numerics": {"riemann": "roe"}}, "numerics.riemann"),
        ({"sensors": {"s": [2.0]}}, "sensors.s"),
        (
            {"grid": {"x": {"points": [0.0, 1.0], "cells": [10], "ratios": [-2.0]}}},
            "grid.x.ratios[0]",
        ),
        ({"materials": {"gas": {"eos": "ideal-gas", "gamma": 0.5}}}, "materials.gas.gamma"),
        ({"initial": {"material": "steam", "density": 1.0, "pressure": 1.0}}, "initial.material"),
        (
            {
                "regions": [
                    {
                        "shape": "box",
                        "lo": [0.0],
                        "hi": [0.5],
                        "material": "gas",
                        "density": -1.0,
                        "pressure": 1.0,
                    }
                ]
            },
            "regions[0].density",
        ),
    ],
)
def test_bad_case_fields(sets, field):
    with pytest.raises(InputError) as e:
        built(case("sod", **sets))
    assert e.value.field == field, str(e.value)


def test_volume_fractions_outside_range_or_not_summing_to_one():
    from jaximplode.fluid.model import check_volume_fractions

    with pytest.raises(InputError, match="volume_fraction"):
        check_volume_fractions([[1.2, 0.5]])
    with pytest.raises(InputError, match="sum"):
        check_volume_fractions([[0.5, 0.5], [0.6, 0.6]])
    check_volume_fractions([[0.3, 1.0], [0.7, 0.0]])


def test_cli_unknown_key_and_bad_value_exit_2(capsys, tmp_path):
    assert main(["run", "sod", "--out", str(tmp_path), "--set", "numerics.cfll=0.3"]) == 2
    assert "numerics.cfll" in capsys.readouterr().err
    assert main(["run", "sod", "--out", str(tmp_path), "--set", "numerics.cfl=2"]) == 2
    assert "numerics.cfl" in capsys.readouterr().err
    assert main(["run", "sod", "--out", str(tmp_path), "--set", "numerics.dtype=float16"]) == 2
    assert "numerics.dtype" in capsys.readouterr().err
