"""Central type aliases (shapes in the names; runtime-checked only in tests)."""

from jaxtyping import Array, Bool, Float, Int

Scalar = Float[Array, ""]
Field = Float[Array, "..."]
"""A cell field over the grid, shape ``(nx,)``, ``(nx, ny)`` or ``(nx, ny, nz)``."""
Prim = Float[Array, "nvar ..."]
Cons = Float[Array, "nvar ..."]

__all__ = ["Array", "Bool", "Float", "Int", "Scalar", "Field", "Prim", "Cons"]
