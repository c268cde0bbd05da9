"""``jaximplode optimize``: Adam with an augmented Lagrangian over ``Params`` leaves.

The problem: the lightest wall (mass per length ``rho pi t (D - t)``) over the wall
thickness ``t`` and the outer diameter ``D`` whose collapse pressure stays above a target
while the bore ``D - 2t`` stays above a limit. Both constraints are active at the optimum
(mass falls with ``t`` and with ``D``; the pressure needs ``t / R``): a vertex.

- CI (analytic, seconds): with the elastic ring's buckling pressure
  ``E t^3 / (4 R^3 (1 - nu^2))`` the vertex is known in closed form; the command line
  converges to it, writes its JSON and figure, and its optimum lies within one grid spacing
  of the lightest feasible design of a ``vmap``ped 8 x 8 grid; bad input raises, naming the
  field, before any compile.
- slow (over an hour on two shared cores): the same problem with the shell predictor's
  collapse pressure (the dynamic ramp, traced) on a coarse mesh: converged, feasible,
  within one grid spacing of the lightest feasible design of an 8 x 8 ``vmap``ped grid.
"""

import argparse
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode.errors import InputError
from jaximplode.workflows._common import implosion_case, with_leaves
from jaximplode.workflows.coarse import SHELL_ONLY as SHELL_SETS
from jaximplode.workflows.optimize import optimize
from jaximplode.workflows.optimize_cli import add_parser
from jaximplode.workflows.optimize_problems import ShellProblem, design_problem

KEYS = ("tube.thickness", "tube.outer_diameter")
BOUNDS = {"tube.thickness": (5e-4, 1.5e-3), "tube.outer_diameter": (0.035, 0.045)}
BORE, P_RING = 0.036, 2.5e6


def _cli(argv):
    parser = argparse.ArgumentParser(prog="jaximplode")
    add_parser(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.func(args)


def _grid(problem, names, n=8):
    """Every quantity of `names` on an n x n grid over BOUNDS, in one vmapped call."""
    axes = [np.linspace(*BOUNDS[k], n) for k in KEYS]
    T, D = (a.ravel() for a in np.meshgrid(*axes, indexing="ij"))
    base = problem.nominal_params
    f = lambda t, d: problem.quantities(with_leaves(base, KEYS, [t, d]), names)
    q = jax.jit(jax.vmap(f))(jnp.asarray(T), jnp.asarray(D))
    return T, D, {k: np.asarray(v) for k, v in q.items()}, [a[1] - a[0] for a in axes]


def _grid_best(T, D, q, constraints):
    ok = np.ones(T.shape, bool)
    for name, lo in constraints:
        ok &= q[name] >= lo
    assert ok.any() and not ok.all()  # the constraints cut the grid
    i = np.flatnonzero(ok)[np.argmin(q["mass_per_length"][ok])]
    return T[i], D[i]


def test_cli_converges_to_the_analytic_vertex_and_the_grid(tmp_path):
    out = tmp_path / "opt"
    argv = ["optimize", "free-field", "--out", str(out), "--quiet"]
    argv += [f"--param={k}={lo}:{hi}" for k, (lo, hi) in BOUNDS.items()]
    argv += [
        f"--constraint=ring_buckling_pressure>={P_RING}",
        f"--constraint=inner_diameter>={BORE}",
    ]
    assert _cli(argv) == 0
    rec = json.loads((out / "optimize.json").read_text())
    assert (out / "optimize.png").stat().st_size > 0
    assert rec["converged"] and rec["reason"] == "kkt"
    assert all(c["satisfied"] for c in rec["constraints"])
    assert rec["history"] and rec["outer_iterations"][-1]["stationarity"] <= 2e-3
    t, d = (rec["optimum"][k] for k in KEYS)
    # the vertex: t / R = c from the ring formula, D - 2t = the bore
    problem = ShellProblem(implosion_case("free-field", purpose="test"), need_ramp=False)
    E, nu = (
        float(v) for v in (problem.nominal_params.material.E, problem.nominal_params.material.nu)
    )
    k = (4 * P_RING * (1 - nu**2) / E) ** (1 / 3)
    t_exact = k * BORE / (2 - k)
    print(
        f"\noptimum t = {t:.6e}, D = {d:.6e}; exact t = {t_exact:.6e}, D = {BORE + 2 * t_exact:.6e}"
    )
    assert abs(t - t_exact) <= 1e-3 * t_exact
    assert abs(d - (BORE + 2 * t_exact)) <= 1e-3 * d
    names = ("mass_per_length", "ring_buckling_pressure", "inner_diameter")
    T, D, q, h = _grid(problem, names)
    tg, dg = _grid_best(T, D, q, [("ring_buckling_pressure", P_RING), ("inner_diameter", BORE)])
    print(f"grid best t = {tg:.4e}, D = {dg:.4e}; spacing {h}")
    assert abs(t - tg) <= h[0] and abs(d - dg) <= h[1]
    assert rec["objective"]["value"] <= q["mass_per_length"][(T == tg) & (D == dg)][0]


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"objective": "mass"}, "objective"),
        ({"constraints": ["collapse_presure>=1e6"]}, "constraint"),
        ({"constraints": ["ring_buckling_pressure=>1e6"]}, "--constraint"),
        ({"constraints": ["ring_buckling_pressure>=0"]}, "constraint ring_buckling_pressure"),
        ({"params": ("tube.thicknes",)}, "params"),
        ({"params": ("imperfections.amplitudes",)}, "params"),
        ({"bounds": {"tube.thickness": (1e-3, 2e-3)}}, "x0['tube.thickness']"),
        ({"bounds": {"tube.length": (0.1, 1.0)}}, "bounds"),
        ({"max_outer": 0}, "max_outer"),
        ({"learning_rate": -1.0}, "learning_rate"),
    ],
)
def test_bad_input_raises_naming_the_field(kwargs, field):
    problem = ShellProblem(implosion_case("free-field", purpose="test"), need_ramp=False)
    args = {"params": ("tube.thickness",), "constraints": ["ring_buckling_pressure>=2e6"]}
    with pytest.raises(InputError) as e:
        optimize(problem, **(args | kwargs))
    assert e.value.field == field


def test_bad_cli_and_case_input_raise_before_any_compile(tmp_path):
    with pytest.raises(InputError) as e:
        design_problem("free-field", ("mass_per_length", "spikes"))
    assert e.value.field == "quantity"
    with pytest.raises(InputError) as e:
        design_problem("sod", ("mass_per_length",))
    assert e.value.field == "kind"
    base = ["optimize", "free-field", "--out", str(tmp_path / "o"), "--quiet"]
    for extra, field in (
        (["--param=tube.thickness=1e-3"], "--param"),
        (["--constraint=spike>=1e6", "--sensor=nowhere"], "sensor"),
        ([], "--constraint"),
    ):
        with pytest.raises(InputError) as e:
            _cli(base + extra)
        assert e.value.field == field
    assert not (tmp_path / "o" / "optimize.json").exists()


@pytest.mark.slow
def test_shell_predictor_optimum_lies_within_the_grid_resolution():
    """The collapse pressure of the shell predictor's ramp: the target 1.2 times the
    nominal design's; optimum against the lightest feasible design of an 8 x 8 grid."""
    case = implosion_case("free-field", SHELL_SETS, purpose="test")
    problem = design_problem(case, ("mass_per_length", "collapse_pressure"), bounds=BOUNDS)
    names = ("mass_per_length", "collapse_pressure", "inner_diameter")
    p0 = float(
        jax.jit(lambda p: problem.quantities(p, names))(problem.nominal_params)["collapse_pressure"]
    )
    target = 1.2 * p0
    res = optimize(
        problem,
        params=KEYS,
        constraints=[f"collapse_pressure>={target}", f"inner_diameter>={BORE}"],
        bounds=BOUNDS,
        progress=lambda r: print(r["outer"], r["x"], r["feasibility"], r["stationarity"]),
    )
    T, D, q, h = _grid(problem, names)
    tg, dg = _grid_best(T, D, q, [("collapse_pressure", target), ("inner_diameter", BORE)])
    t, d = (res.x[k] for k in KEYS)
    print(
        f"\nnominal p_c {p0:.6g} Pa; optimum {res.x} ({res.reason}, {res.n_evaluations} runs, "
        f"{res.wall_s:.0f} s); grid best t = {tg:.4e}, D = {dg:.4e}; spacing {h}"
    )
    assert res.converged and res.feasible()
    assert abs(t - tg) <= h[0] and abs(d - dg) <= h[1]
