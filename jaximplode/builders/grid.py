"""The fluid grid of an implosion run as a traced function of the geometry.

The axisymmetric ``(r, z)`` grid has uniform cells around the tube and along the
refined zone beyond it, then cells growing by the discretisation's ``ratio`` (see
:mod:`jaximplode.cases.implosion_kind`). The control points (the closed base, the caps at
``mid_height -/+ L/2``, the end of the refined zone, the open end extended by its end
correction; in the free field the caps at ``-/+ L/2`` and the domain's faces) are functions
of :class:`~jaximplode.params.Params`; the cells between them are the discretisation's
fixed counts, so the tube's length and the confinement's size are differentiable and
configurations with equal counts batch. With host (numpy) parameters the arithmetic is the
case builder's, to the last bit.
"""

from __future__ import annotations

from ..grid import progressive_nodes
from ..params import Params

__all__ = ["fluid_nodes"]


def fluid_nodes(params: Params, disc):
    """``(r_nodes, z_nodes, z_a, z_b)`` (m): the fluid grid's node coordinates and the caps'
    axial positions, for `params` at `disc`'s cell counts."""
    tb, cf = params.tube, params.confinement
    L = tb.length
    if disc.setup == "semi-confined":
        Rc = 0.5 * cf.inner_diameter
        za, zb = cf.mid_height - L / 2, cf.mid_height + L / 2
        top = cf.length + cf.end_correction
        zr = zb + disc.refined_length if disc.graded_z else top
        rn = progressive_nodes([0.0, Rc], disc.r_cells, [1.0])
        pts, rts = [0.0, za, zb, zr], [1.0, 1.0, 1.0]
        if disc.graded_z:
            pts.append(top)
            rts.append(disc.ratio)
        zn = progressive_nodes(pts, disc.z_cells, rts, field="grid.z")
        return rn, zn, za, zb
    Rd, H, ratio = disc.domain_radius, disc.domain_half_length, disc.ratio
    R = (tb.outer_diameter - tb.thickness) / 2.0
    Ro = R + tb.thickness / 2.0
    za, zb = -L / 2, L / 2
    r1 = Ro + disc.refined_length if disc.graded_r else Rd
    rp, rr = [0.0, r1], [1.0]
    if disc.graded_r:
        rp.append(Rd)
        rr.append(ratio)
    rn = progressive_nodes(rp, disc.r_cells, rr, field="grid.r")
    z1 = zb + disc.refined_length if disc.graded_z else H
    zp, zr_ = [-z1, za, zb, z1], [1.0, 1.0, 1.0]
    if disc.graded_z:
        zp = [-H] + zp + [H]
        zr_ = [1.0 / ratio] + zr_ + [ratio]
    zn = progressive_nodes(zp, disc.z_cells, zr_, field="grid.z")
    return rn, zn, za, zb
