"""Column colouring and sparsity pattern of the shell's tangent stiffness.

A node's internal force depends only on the nodes within two grid steps (the curvatures'
second differences), so the Jacobian of the force is banded on the periodic (theta, z) grid
and nodes that are five steps apart in both directions can be perturbed together: the whole
Jacobian comes from ``3 k_theta k_z`` Jacobian-vector products, one per colour and direction
(Curtis, Powell & Reid 1974, "On the estimation of sparse Jacobian matrices", IMA J. Appl.
Math. 13). The ring takes the fewest colours that keep equal colours ``w`` steps apart,
``ceil(n / floor(n / w))``.

:class:`JacobianPattern` holds the seed directions and the index arrays that scatter the
products into the matrix on the free degrees of freedom; with rigid caps (``end_axial =
"rigid"``) each end ring's axial DOFs are one unknown, the cap's translation, and the matrix
is ``T^T K T`` with ``T`` the 0/1 map from the unknowns to the free DOFs. Host side (NumPy);
the pattern of a mesh is built once and cached.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np

if TYPE_CHECKING:
    from jaximplode.shell.model import ShellModel

__all__ = ["JacobianPattern", "colour_pattern", "jacobian_pattern"]


def _ring_colouring(n: int, w: int) -> np.ndarray:
    """Colours of the `n` nodes of a periodic ring such that nodes closer than `w` steps
    differ, with the fewest colours, ``k = ceil(n / floor(n / w))``: nodes of one colour are
    at least `w` steps apart around the ring, so a colour holds at most ``floor(n / w)`` of
    them, and no colouring has fewer. This one cuts the ring into ``floor(n / w)`` runs of
    length ``k`` or ``k - 1`` (both at least `w`), each coloured 0, 1, 2, ... . A ring of
    at most `w` nodes gets one colour per node."""
    if n <= w:
        return np.arange(n)
    q = n // w
    k = -(-n // q)
    sizes = [k] * (n - q * (k - 1)) + [k - 1] * (q * k - n)
    return np.concatenate([np.arange(m) for m in sizes])


def colour_pattern(n_theta: int, n_z: int, reach: int = 2):
    """Column colouring of the node grid for a force stencil of half-width `reach`: node
    ``(i, j)`` gets colour ``c_theta(i) k_z + (j mod k_z)``, with ``c_theta`` the fewest
    colours of the periodic ring that keep equal colours ``2 reach + 1`` steps apart
    (:func:`_ring_colouring`; 6 for the default 32 nodes, where ``i mod 8`` needed 8) and
    ``k_z = 2 reach + 1``; returns ``(colour (nt, nz) int, n_colours, offsets)``."""
    w = 2 * reach + 1
    ct = _ring_colouring(n_theta, w)
    kt = int(ct.max()) + 1
    kz = min(w, n_z)
    j = np.arange(n_z)[None, :]
    colour = ct[:, None] * kz + (j % kz)
    dz = range(-reach, reach + 1) if n_z > 1 else (0,)
    offsets = [(a, b) for a in range(-reach, reach + 1) for b in dz]
    return colour, kt * kz, offsets


@dataclasses.dataclass(frozen=True, eq=False)
class JacobianPattern:
    """Static index arrays of the coloured Jacobian restricted to the free DOFs. Compared and
    hashed by identity (``eq=False``), so one cached instance is a jit-static argument."""

    tangents: np.ndarray  # (n_colours * 3, nt, nz, 3) 0/1 seed directions
    src: np.ndarray  # flat indices into the stacked JVPs
    rows: np.ndarray  # the unknown's row (tied rings' entries are summed: T^T K T)
    cols: np.ndarray  # the unknown's column
    free_idx: np.ndarray  # flat full-DOF index of each free DOF
    n_free: int
    rigid: np.ndarray  # (n_rigid, 3) mode kinds present: translations e_x, e_y, e_z, rot_z
    group: np.ndarray  # (n_free,) the unknown each free DOF is: rigid caps tie a ring's axial
    n_red: int  # number of unknowns (n_free without rigid caps)
    counts: np.ndarray  # (n_red,) free DOFs per unknown

    def reduce(self, v):
        """Free-DOF forces ``(..., n_free)`` to the unknowns' (``T^T v``: a tied ring's sum)."""
        if self.n_red == self.n_free:
            return v
        w = jax.ops.segment_sum(jnp.moveaxis(v, -1, 0), self.group, self.n_red)
        return jnp.moveaxis(w, 0, -1)

    def expand(self, d):
        """The unknowns' displacements ``(n_red,)`` to the free DOFs (``T d``)."""
        if self.n_red == self.n_free:
            return d
        return d[self.group]


def _build_pattern(model: ShellModel) -> JacobianPattern:
    nt, nz = model.n_theta, model.n_z
    free = np.asarray(model.free) > 0.5
    colour, nc, offsets = colour_pattern(nt, nz)
    tangents = np.zeros((nc * 3, nt, nz, 3))
    for c in range(nc):
        for d in range(3):
            tangents[c * 3 + d, ..., d] = (colour == c) * free[..., d]
    full = nt * nz * 3
    free_flat = free.reshape(-1)
    free_idx = np.flatnonzero(free_flat)
    to_free = -np.ones(full, dtype=np.int64)
    to_free[free_idx] = np.arange(free_idx.size)
    I, J = np.meshgrid(np.arange(nt), np.arange(nz), indexing="ij")
    src, rows, cols = [], [], []
    for a, b in offsets:
        Ic, Jc = (I + a) % nt, J + b
        ok = (Jc >= 0) & (Jc < nz)
        Ir, Jr, Ic, Jc = I[ok], J[ok], Ic[ok], Jc[ok]
        cc = colour[Ic, Jc]
        for dd in range(3):
            for d in range(3):
                r = (Ir * nz + Jr) * 3 + dd
                col = (Ic * nz + Jc) * 3 + d
                s = ((cc * 3 + d) * nt + Ir) * nz * 3 + Jr * 3 + dd
                rows.append(r)
                cols.append(col)
                src.append(s)
    rows, cols, src = (np.concatenate(v) for v in (rows, cols, src))
    # the same column node can be reached by two offsets only on tiny grids: keep one
    key = rows * full + cols
    _, first = np.unique(key, return_index=True)
    rows, cols, src = rows[first], cols[first], src[first]
    keep = (to_free[rows] >= 0) & (to_free[cols] >= 0)
    kinds = [k for k in range(3) if np.all(free[..., k])]
    if np.all(free[..., :2]):
        kinds.append(3)
    # rigid caps: each end ring's axial DOFs are one unknown, the cap's translation
    rep = np.arange(free_idx.size)
    if model.end_axial == "rigid" and nz > 1:
        comp, row = free_idx % 3, (free_idx // 3) % nz
        for jj in (0, nz - 1):
            members = np.flatnonzero((comp == 2) & (row == jj))
            rep[members] = members[0]
    _, group = np.unique(rep, return_inverse=True)
    counts = np.bincount(group)
    return JacobianPattern(
        tangents=tangents,
        src=src[keep],
        rows=group[to_free[rows[keep]]],
        cols=group[to_free[cols[keep]]],
        free_idx=free_idx,
        n_free=int(free_idx.size),
        rigid=np.asarray(kinds, dtype=np.int64),
        group=group,
        n_red=int(counts.size),
        counts=counts,
    )


_PATTERNS: dict = {}


def jacobian_pattern(model: ShellModel) -> JacobianPattern:
    """The :class:`JacobianPattern` of `model`'s mesh and supports (built once, cached)."""
    key = (model.n_theta, model.n_z, model.end_axial, np.asarray(model.free).tobytes())
    if key not in _PATTERNS:
        _PATTERNS[key] = _build_pattern(model)
    return _PATTERNS[key]
