"""Boundary conditions, set per face, as ghost cells (two layers) of primitive variables.

- `Wall`: rigid reflecting wall (mirror state, normal velocity reversed). `Symmetry` and
  `Axis` are the same operation (inviscid flow); `Axis` is the r = 0 line, whose face area is
  zero in cylindrical, spherical and axisymmetric geometry.
- `Transmissive`: zero-gradient extrapolation.
- `Periodic`: wrap-around (must be set on both faces of an axis).
- `Characteristic`: non-reflecting far field from the linear characteristic (Riemann)
  invariants :math:`p \\pm Z u_n` (Thompson, J. Comput. Phys. 68, 1987, in its simplest
  acoustic form): the outgoing invariant comes from the interior, the incoming one from the
  far-field state ``(p_far(t), u_far)``. With a time table for ``p_far`` this is the
  prescribed-pressure (hydrostatic loading ramp) boundary through which outgoing waves still
  leave, as LS-DYNA's non-reflecting faces with an applied pressure.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp
from jax import lax

from ..eos.base import as_leaf


def _layers(q, k: int, axis: int, side: int):
    """The `k` layers of `q` next to its face `side` (0 low, 1 high) of array axis `axis`,
    in array order."""
    n = q.shape[axis]
    return (
        lax.slice_in_dim(q, 0, k, axis=axis)
        if side == 0
        else lax.slice_in_dim(q, n - k, n, axis=axis)
    )


class AbstractBoundary(eqx.Module):
    @abc.abstractmethod
    def ghosts(self, model, q, axis: int, side: int, t):
        """Two ghost layers beyond face `side` (0 low, 1 high) of array axis `axis`, ordered
        as they sit in the padded array. `q` are the interior primitives."""


def history_at(values, times, t):
    """A boundary's prescribed value at time `t` (s): `values` as they are where `times` is
    empty (a constant), else piecewise linear through ``(times, values)``, held constant
    outside them."""
    if times.size == 0:
        return values
    return jnp.interp(t, times, values)


def _flip_normal(model, g, axis):
    iu = model.i_mom + axis - 1
    return g.at[iu].multiply(-1.0)


class Wall(AbstractBoundary):
    """Rigid reflecting wall, at rest or moving normal to itself.

    **Arguments:** `velocity` (m/s), the wall's normal velocity along the axis (positive
    towards +x whichever face it is), a scalar or values at `times` (s). The wall stays at
    its grid face (the small-displacement, acoustic approximation): the ghost state mirrors
    the velocity about the wall's, so the face Riemann problem has u* = velocity.
    """

    velocity: object = eqx.field(converter=as_leaf, default=0.0)
    times: object = eqx.field(converter=as_leaf, default=())

    def velocity_at(self, t):
        return history_at(self.velocity, self.times, t)

    def ghosts(self, model, q, axis, side, t):
        g = _layers(q, 2, axis, side)
        g = _flip_normal(model, jnp.flip(g, axis=axis), axis)
        iu = model.i_mom + axis - 1
        return g.at[iu].add(2.0 * self.velocity_at(t))


class Symmetry(Wall):
    """Symmetry plane (identical to a wall for inviscid flow)."""


class Axis(Wall):
    """The symmetry axis r = 0 (identical to a wall; the face area there is zero)."""


class Transmissive(AbstractBoundary):
    """Zero-gradient outflow."""

    def ghosts(self, model, q, axis, side, t):
        e = _layers(q, 1, axis, side)
        return jnp.concatenate([e, e], axis=axis)


class Periodic(AbstractBoundary):
    """Periodic wrap-around."""

    def ghosts(self, model, q, axis, side, t):
        return _layers(q, 2, axis, 1 - side)


class Characteristic(AbstractBoundary):
    """Non-reflecting far field with a (possibly time-dependent) far-field pressure.

    **Arguments:**

    - `p_far`: far-field pressure (Pa): a scalar, or values at `times`.
    - `times`: sample times (s) of `p_far`, increasing; empty for a constant pressure.
      Linear interpolation in between, held constant outside.
    - `u_far`: far-field normal velocity (m/s), default 0.
    """

    p_far: object = eqx.field(converter=as_leaf)
    times: object = eqx.field(converter=as_leaf, default=())
    u_far: object = eqx.field(converter=as_leaf, default=0.0)

    def pressure_at(self, t):
        return history_at(self.p_far, self.times, t)

    def ghosts(self, model, q, axis, side, t):
        e = _layers(q, 1, axis, side)
        iu = model.i_mom + axis - 1
        ip = model.i_E
        s = -1.0 if side == 0 else 1.0
        rho = model.density(e)
        z = rho * model.sound_speed_prim(e)
        w_out = e[ip] + s * z * e[iu]
        w_in = self.pressure_at(t) - s * z * self.u_far
        pb = 0.5 * (w_out + w_in)
        ub = (w_out - w_in) / (2.0 * s * z)
        g = e.at[ip].set(pb).at[iu].set(ub)
        return jnp.concatenate([g, g], axis=axis)


class PressureInlet(Characteristic):
    """A prescribed pressure history through a non-reflecting face (the loading ramp)."""


class Reservoir(AbstractBoundary):
    """A face open to a large reservoir held at pressure `p_res` (Pa; a scalar or values at
    `times` (s)): the ghost pressure is the reservoir's, density and velocity are
    extrapolated. Waves reach it and reflect inverted (reflection coefficient -1), the
    low-frequency limit of an open pipe end into a much larger vessel (Kinsler et al.,
    *Fundamentals of Acoustics*, 2000, section 10.3; the end correction 0.6 a is neglected)."""

    p_res: object = eqx.field(converter=as_leaf)
    times: object = eqx.field(converter=as_leaf, default=())

    def pressure_at(self, t):
        return history_at(self.p_res, self.times, t)

    def ghosts(self, model, q, axis, side, t):
        e = _layers(q, 1, axis, side)
        # the pressure mirrored about the reservoir's puts p_res on the face
        g = e.at[model.i_E].set(2.0 * self.pressure_at(t) - e[model.i_E])
        return jnp.concatenate([g, g], axis=axis)


def pad(model, q, axis: int, bcs, t):
    """Pad primitives `q` with two ghost layers on both sides of array axis `axis`."""
    lo, hi = bcs
    return jnp.concatenate(
        [lo.ghosts(model, q, axis, 0, t), q, hi.ghosts(model, q, axis, 1, t)], axis=axis
    )


def padded_metrics(nodes):
    """Centres and widths (m) of one axis with two mirrored ghost cells each side."""
    h = nodes[1:] - nodes[:-1]
    hp = jnp.concatenate([h[1:2], h[0:1], h, h[-1:], h[-2:-1]])
    x0, x1 = nodes[0], nodes[-1]
    xc = 0.5 * (nodes[1:] + nodes[:-1])
    lo = jnp.stack([x0 - h[0] - 0.5 * h[1], x0 - 0.5 * h[0]])
    hi = jnp.stack([x1 + 0.5 * h[-1], x1 + h[-1] + 0.5 * h[-2]])
    return jnp.concatenate([lo, xc, hi]), hp
