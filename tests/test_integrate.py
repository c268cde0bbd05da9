"""``jaximplode.simulate`` (the integrate package) against the runners it replaces, its
adjoints against each other and against central differences, and its transforms.

- The fluid: the original nested-scan runner (kept below as the reference) on Sod's
  shock tube (first order, forward Euler: the compile is most of the cost), bit for bit in
  float64, checkpointed and forward (the direct scan in the other tests); the save times
  are landed on exactly.
- The shell: ``jaximplode.shell.dynamics.simulate`` on a ring under a pressure ramp, bit
  for bit.
- slow: the coupled mode (b): ``jaximplode.coupling.coupled.advance`` for 10 steps, bit for
  bit (its compile alone takes minutes on two cores).
- Gradients of a sensor-pressure integral: direct, checkpointed and forward mode agree
  within 1e-10 and match a central difference.
- jit equals no-jit; vmap over two initial states equals a loop.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaximplode import results as R
from jaximplode.eos import IdealGas, StiffenedGas
from jaximplode.errors import InputError
from jaximplode.fluid import boundary as B
from jaximplode.fluid.diagnostics import Sensors, reductions
from jaximplode.fluid.fill import Box, volume_fraction
from jaximplode.fluid.model import FluidModel
from jaximplode.fluid.reconstruction import FirstOrder
from jaximplode.fluid.solver import FluidSolver, ForwardEuler
from jaximplode.grid import Grid, uniform_nodes
from jaximplode.integrate import (
    CheckpointAdjoint,
    DirectAdjoint,
    FluidSystem,
    ForwardAdjoint,
    SaveAt,
    ShellSystem,
    simulate,
)

N = 40


def tube(ratio=20.0, dt=None, simple=False):
    """A water | air shock tube (stiffened gas | ideal gas) of N cells; pressure `ratio`.
    The default scheme (MUSCL, HLLC, SSP-RK3), or with `simple` first order and forward
    Euler (a smaller program: these tests are dominated by compile time)."""
    g = Grid((uniform_nodes(0.0, 1.0, N),))
    m = FluidModel((StiffenedGas(4.4, 6e8), IdealGas(1.4)), ("water", "air"), 1)
    scheme = dict(reconstruction=FirstOrder(), stepper=ForwardEuler()) if simple else {}
    s = FluidSolver(
        m,
        g,
        ((B.Wall(), B.Transmissive()),),
        dt_fixed=None if dt is None else jnp.asarray(dt),
        **scheme,
    )
    f = volume_fraction(g, Box([0.0], [0.5]))
    a = jnp.clip(f, 1e-6, 1 - 1e-6)
    x = jnp.zeros(N)
    U0 = m.prim_to_cons(jnp.stack([1000 + x, 1.2 + x, x, 1e5 * (1 + (ratio - 1) * f), a]))
    return s, s.init(U0), Sensors(jnp.asarray([[0.6]]), ("s",))


def sod(ratio=10.0, dt=None, simple=False):
    """Sod's shock tube (ideal gas; density ratio 8, pressure `ratio`) of N cells, with the
    scheme of :func:`tube`."""
    g = Grid((uniform_nodes(0.0, 1.0, N),))
    m = FluidModel((IdealGas(1.4),), ("gas",), 1)
    scheme = dict(reconstruction=FirstOrder(), stepper=ForwardEuler()) if simple else {}
    dt_fixed = None if dt is None else jnp.asarray(dt)
    s = FluidSolver(m, g, ((B.Wall(), B.Transmissive()),), dt_fixed=dt_fixed, **scheme)
    f = volume_fraction(g, Box([0.0], [0.5]))
    U0 = m.prim_to_cons(jnp.stack([0.125 + 0.875 * f, 0.0 * f, 1e5 * (1 + (ratio - 1) * f)]))
    return s, s.init(U0), Sensors(jnp.asarray([[0.6]]), ("s",))


def reference_fluid_runner(solver, state0, sensors, t1, n_blocks, save_every):
    """The scanned fluid runner as it was before the integrate package (the reference):
    an outer scan over checkpointed blocks, each an inner scan of steps + reductions."""

    def body(st, _):
        new = solver.step(st, t1)
        out = reductions(solver, new.U, sensors)
        out["t"] = new.t
        out["valid"] = new.step > st.step
        return new, out

    block = jax.checkpoint(lambda st: jax.lax.scan(body, st, None, length=save_every))
    st, hist = jax.lax.scan(lambda st, _: block(st), state0, None, length=n_blocks)
    return st, jax.tree.map(lambda x: x.reshape((-1,) + x.shape[2:]), hist)


def test_fluid_reproduces_the_scanned_runner_bit_for_bit():
    solver, st0, sens = sod(simple=True)
    t1 = 1.1e-4  # reached after 17 of the 24 steps: the last ones are no-ops
    ref_state, ref = eqx.filter_jit(reference_fluid_runner)(solver, st0, sens, t1, 4, 6)
    assert int(ref_state.step) < 24 and not bool(ref["valid"][-1])
    system = FluidSystem(solver, sens)
    for adjoint in (CheckpointAdjoint(every=6), ForwardAdjoint()):
        sol = simulate(system, st0, t1=t1, saveat=SaveAt(steps=1), adjoint=adjoint, max_steps=24)
        name = type(adjoint).__name__
        assert int(sol.result) == R.OK and int(sol.n_steps) == int(ref_state.step), name
        for a, b in zip(jax.tree.leaves(sol.state), jax.tree.leaves(ref_state), strict=True):
            np.testing.assert_array_equal(a, b, err_msg=name)
        np.testing.assert_array_equal(sol.history_t, ref["t"], err_msg=name)
        np.testing.assert_array_equal(sol.history_valid, ref["valid"], err_msg=name)
        for k, v in sol.history.items():
            np.testing.assert_array_equal(v, ref[k], err_msg=f"{name} {k}")


def _as_reductions(system, state):
    return system.reductions(state)


def test_save_times_are_landed_on_and_saved():
    solver, st0, sens = sod(simple=True)
    ts = jnp.asarray([0.0, 5e-5, 5e-5, 1e-4, 1.0])
    sol = simulate(
        FluidSystem(solver, sens),
        st0,
        t1=1.5e-4,
        saveat=SaveAt(steps=1, ts=ts, fn=_as_reductions),
        adjoint=DirectAdjoint(),
        max_steps=40,
    )
    assert int(sol.result) == R.OK
    np.testing.assert_array_equal(sol.ts_valid, [True, True, True, True, False])
    assert sol.fields.shape == (5, 3, N)
    np.testing.assert_array_equal(sol.fields[0], solver.model.cons_to_prim(st0.U))
    t = np.where(sol.history_valid, sol.history_t, np.nan)
    for i in (1, 3):  # the run steps onto each save time exactly
        (j,) = np.nonzero(t == float(ts[i]))[0]
        np.testing.assert_array_equal(sol.values["sensors"][i], sol.history["sensors"][j])
    np.testing.assert_array_equal(sol.fields[1], sol.fields[2])
    np.testing.assert_array_equal(sol.fields[4], 0.0)


def test_bad_loop_settings_are_refused():
    solver, st0, sens = sod(simple=True)
    with pytest.raises(InputError) as e:
        simulate(FluidSystem(solver, sens), st0, t1=1.0, saveat=SaveAt(steps=4), max_steps=10)
    assert e.value.field == "max_steps"
    with pytest.raises(InputError) as e:
        SaveAt(steps=0)
    assert e.value.field == "saveat.steps"
    with pytest.raises(InputError) as e:
        SaveAt(ts=[2.0, 1.0])
    assert e.value.field == "saveat.ts"
    with pytest.raises(InputError) as e:
        simulate(FluidSystem(solver, sens), st0, {"E": 1.0}, t1=1.0, max_steps=4)
    assert e.value.field == "params"


def test_shell_reproduces_the_shell_runner_bit_for_bit():
    from jaximplode.shell import PressureRamp, aluminium_6061_t6, init_state, make_ring
    from jaximplode.shell import simulate as shell_simulate

    ring = make_ring(0.02, 0.001, aluminium_6061_t6(elastic=True), 24, ovality=0.01)
    load = PressureRamp(0.0, 2e11, 1e7)
    dt = float(ring.stable_dt(0.8))
    s0 = init_state(ring, load, dt=dt)
    # dt and damping as arrays (traced), as ShellSystem holds them
    ref_s, ref_h = shell_simulate(
        ring, s0, load, dt=jnp.asarray(dt), n_save=5, save_every=8, damping=jnp.asarray(50.0)
    )
    sol = simulate(
        ShellSystem(ring, load, dt, damping=50.0),
        s0,
        t1=1.0,  # beyond the 40 steps: every step is a full one
        saveat=SaveAt(steps=8),
        adjoint=DirectAdjoint(),
        max_steps=40,
    )
    assert int(sol.result) == R.MAX_STEPS and int(sol.n_steps) == 40
    for a, b in zip(jax.tree.leaves(sol.state), jax.tree.leaves(ref_s), strict=True):
        np.testing.assert_array_equal(a, b)
    for k, v in ref_h.items():
        np.testing.assert_array_equal(sol.history[k], v, err_msg=k)
    assert bool(np.all(sol.history_valid))


def _sensor_integral(ratio, adjoint, every=1):
    """The time integral (Pa s) of the sensor pressure over 30 steps of fixed dt."""
    solver, st0, sens = sod(ratio, dt=5.0e-6, simple=True)
    sol = simulate(
        FluidSystem(solver, sens),
        st0,
        t1=jnp.inf,
        saveat=SaveAt(steps=every),
        adjoint=adjoint,
        max_steps=30,
    )
    return 5.0e-6 * every * jnp.sum(jnp.where(sol.history_valid, sol.history["sensors"][:, 0], 0))


def test_adjoints_agree_with_each_other_and_with_central_differences():
    r0 = 10.0
    g_direct = jax.jit(jax.grad(lambda r: _sensor_integral(r, DirectAdjoint())))(r0)
    g_ckpt = jax.jit(jax.grad(lambda r: _sensor_integral(r, CheckpointAdjoint(every=5))))(r0)
    # forward mode; its primal outputs give the central difference (one compile)
    jvp = jax.jit(lambda r: jax.jvp(lambda x: _sensor_integral(x, ForwardAdjoint()), (r,), (1.0,)))
    g_fwd = jvp(r0)[1]
    h = 1e-4 * r0
    fd = (float(jvp(r0 + h)[0]) - float(jvp(r0 - h)[0])) / (2 * h)
    print(f"\nd/dratio: direct {g_direct:.12e}, checkpointed {g_ckpt:.12e}")
    print(f"forward {g_fwd:.12e}, central difference {fd:.12e}")
    assert float(g_direct) != 0.0
    np.testing.assert_allclose(g_ckpt, g_direct, rtol=1e-10)
    np.testing.assert_allclose(g_fwd, g_direct, rtol=1e-10)
    np.testing.assert_allclose(g_direct, fd, rtol=1e-6)


def test_jit_equals_no_jit_and_vmap_equals_loop():
    solver, st0, sens = sod(simple=True)
    system = FluidSystem(solver, sens)

    def run(st):
        sol = simulate(system, st, t1=1e-4, saveat=SaveAt(steps=2), max_steps=6)
        return sol.history["sensors"], sol.state.U, sol.n_steps

    _, st_b, _ = sod(ratio=5.0, simple=True)
    batch = jax.tree.map(lambda a, b: jnp.stack([a, b]), st0, st_b)
    vm = jax.vmap(run)(batch)
    loop = [run(st0), run(st_b)]
    for i in range(2):
        for a, b in zip(jax.tree.leaves(loop[i]), jax.tree.leaves(vm), strict=True):
            np.testing.assert_allclose(b[i], a, rtol=1e-13, atol=0)
    assert not np.array_equal(loop[0][0], loop[1][0])
    with jax.disable_jit():
        nojit = run(st0)
    for a, b in zip(jax.tree.leaves(loop[0]), jax.tree.leaves(nojit), strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-300)


@pytest.mark.slow  # two compiles of the coupled step, minutes on two cores
def test_coupled_reproduces_advance_bit_for_bit():
    import dataclasses

    from jaximplode.coupling import AddedMass, CoupledSolver, column_maps
    from jaximplode.coupling.coupled import advance
    from jaximplode.integrate import CoupledSystem
    from jaximplode.shell import aluminium_6061_t6, init_state, make_cylinder

    from .coupling.helpers import water_at, water_solver

    fl = water_solver(8, 16, 0.06, 0.12)
    z0, L = 0.03, 0.06
    shell = make_cylinder(0.02, L, 0.001, aluminium_6061_t6(), 8, 5, ovality=0.01, contact=False)
    shell = dataclasses.replace(shell, X=shell.X + jnp.asarray([0.0, 0.0, z0]))
    Wc, Wr, _, _ = column_maps(np.asarray(fl.grid.nodes[1]), z0, L, shell.n_z)
    cs = CoupledSolver(
        fl,
        shell,
        jnp.asarray(z0),
        jnp.asarray(Wc),
        jnp.asarray(Wr),
        AddedMass.build(shell, 1000.0),
        jnp.asarray(0.8),
        n_sub=2,
    )
    p = 2e6
    s0 = init_state(shell, cs.station_load(jnp.full(fl.grid.shape[1:], p)), dt=1e-7)
    st = cs.init(water_at(fl, p), s0)
    sens = Sensors(jnp.asarray([[0.04, 0.06]]), ("s",))
    ref_state, ref = advance(cs, st, jnp.asarray(1.0), sens, 10)
    sol = simulate(
        CoupledSystem(cs, sens),
        st,
        t1=1.0,
        saveat=SaveAt(steps=1),
        adjoint=DirectAdjoint(),
        max_steps=10,
    )
    assert int(ref_state.fluid.result) == R.OK and int(sol.n_steps) == 10
    for a, b in zip(jax.tree.leaves(sol.state), jax.tree.leaves(ref_state), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(sol.history_valid, ref["valid"])
    for k, v in sol.history.items():
        np.testing.assert_array_equal(v, ref[k], err_msg=k)
