"""Reconstruction of face states from cell averages (primitive variables).

MUSCL (van Leer, J. Comput. Phys. 32, 1979) on a non-uniform grid: limited slopes from the
one-sided derivatives, extrapolated to the faces. Phase densities, velocities, pressure and
volume fractions are reconstructed; this keeps an interface advected at uniform (p, u) free of
oscillations (each phase density stays uniform, see :mod:`jaximplode.fluid.model`). All
stencils are static slices along the sweep axis.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jax import lax


def _sl(x, start, stop, axis):
    return lax.slice_in_dim(x, start, stop, axis=axis)


class AbstractLimiter(eqx.Module):
    @abc.abstractmethod
    def __call__(self, a, b):
        """Limited slope from the left and right derivative estimates `a`, `b`."""


class Minmod(AbstractLimiter):
    """Minmod: most dissipative TVD limiter (Roe 1986)."""

    def __call__(self, a, b):
        return 0.5 * (jnp.sign(a) + jnp.sign(b)) * jnp.minimum(jnp.abs(a), jnp.abs(b))


class VanLeer(AbstractLimiter):
    """Van Leer's harmonic limiter (van Leer 1974)."""

    def __call__(self, a, b):
        ab = a * b
        pos = ab > 0
        den = jnp.where(pos, a + b, 1.0)
        return jnp.where(pos, 2.0 * ab / den, 0.0)


class MonotonizedCentral(AbstractLimiter):
    """Monotonized-central limiter (van Leer 1977)."""

    def __call__(self, a, b):
        s = 0.5 * (jnp.sign(a) + jnp.sign(b))
        return s * jnp.minimum(jnp.minimum(2 * jnp.abs(a), 2 * jnp.abs(b)), 0.5 * jnp.abs(a + b))


class AbstractReconstruction(eqx.Module):
    """Maps padded cell values (``n + 2*num_ghost`` along `axis`) to left/right states at the
    ``n + 1`` faces of the interior cells."""

    num_ghost: eqx.AbstractClassVar[int]
    order: eqx.AbstractClassVar[int]

    @abc.abstractmethod
    def __call__(self, q, xc, h, axis: int):
        """**Arguments:** `q` padded primitives, `xc` padded centres (m) and `h` padded widths
        (m), both broadcastable to `q`; `axis` the array axis. **Returns:** ``(qL, qR)``."""


class FirstOrder(AbstractReconstruction):
    """Piecewise-constant (Godunov) reconstruction."""

    num_ghost: ClassVar[int] = 2
    order: ClassVar[int] = 1

    def __call__(self, q, xc, h, axis: int):
        n = q.shape[axis] - 4
        return _sl(q, 1, n + 2, axis), _sl(q, 2, n + 3, axis)


class MUSCL(AbstractReconstruction):
    """Second-order limited linear reconstruction.

    **Arguments:** `limiter` (default `VanLeer()`; `Minmod()` is the most dissipative and
    robust, `MonotonizedCentral()` the sharpest).
    """

    limiter: AbstractLimiter = VanLeer()
    num_ghost: ClassVar[int] = 2
    order: ClassVar[int] = 2

    def __call__(self, q, xc, h, axis: int):
        n = q.shape[axis] - 4
        qm, qc, qp = _sl(q, 0, n + 2, axis), _sl(q, 1, n + 3, axis), _sl(q, 2, n + 4, axis)
        xm, x0, xp = _sl(xc, 0, n + 2, axis), _sl(xc, 1, n + 3, axis), _sl(xc, 2, n + 4, axis)
        # The limiters are 1-homogeneous, so the half-cell increment h/2 L(Δ-/d-, Δ+/d+) is
        # L(Δ- w-, Δ+ w+) with the geometric weights w± = h/(2 d±) computed once per axis
        # (multiplications instead of divisions on every variable).
        hh = 0.5 * _sl(h, 1, n + 3, axis)
        half = self.limiter((qc - qm) * (hh / (x0 - xm)), (qp - qc) * (hh / (xp - x0)))
        right_face = qc + half
        left_face = qc - half
        return _sl(right_face, 0, n + 1, axis), _sl(left_face, 1, n + 2, axis)
