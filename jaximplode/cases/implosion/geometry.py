"""The case side of the ``implosion`` kind's geometry: the tube's radii, the fluid cell
size, the fluid grid's nodes and the sensors (host side).

**Grid.** Axisymmetric ``(r, z)``: uniform cells of ``grid.cell_size`` (m) around the tube
and along the confinement up to ``grid.refined_length`` beyond the tube, then growing by
``grid.ratio`` per cell; the end caps lie on cell faces.
"""

from __future__ import annotations

import math

import jax
import numpy as np

from .. import shell_cases as SC


def shell_geometry(case):
    """``(R, t, L, R_o)`` (m) of the case's tube: its mid-surface radius, wall thickness,
    length and outer radius."""
    R, t, L = SC.tube_geometry(case)
    return R, t, L, R + t / 2.0


def cell_size(case):
    """The fluid cell size (m): ``grid.cell_size``, or if 0 the tube's outer diameter over
    ``grid.cells_across``."""
    h = float(case["grid"]["cell_size"])
    if h > 0:
        return h
    D = float(case["tube"]["outer_diameter"])
    return D / float(case["grid"]["cells_across"])


def segment_cells(lengths, h):
    """The cell count of each uniform segment of `lengths` (m) at cell size `h` (m), at
    least one."""
    return [max(1, int(round(seg / h))) for seg in lengths]


def fluid_nodes(case):
    """Host-side node coordinates ``(r_nodes, z_nodes, z_a, z_b)`` (m) of the fluid grid;
    the caps are at ``z_a``, ``z_b``. Concrete even when called under a trace (a design
    gradient through
    :func:`~jaximplode.cases.implosion.build.build_coupled`)."""
    with jax.ensure_compile_time_eval():
        return _fluid_nodes(case)


def _fluid_nodes(case):
    from ...grid import progressive_nodes

    st, g = case["setup"], case["grid"]
    R, t, L, Ro = shell_geometry(case)
    h = cell_size(case)
    ratio = float(g["ratio"])
    if st["kind"] == "semi-confined":
        Rc = 0.5 * float(st["confinement_inner_diameter"])
        zmid = float(st["mid_height"])
        za, zb = zmid - L / 2, zmid + L / 2
        top = float(st["confinement_length"]) + float(st.get("end_correction", 0.0))
        rn = np.asarray(progressive_nodes([0.0, Rc], [max(1, int(round(Rc / h)))], [1.0]))
        zr = min(zb + float(g["refined_length"]), top)
        pts, cells, rts = [0.0, za, zb, zr], segment_cells([za, L, zr - zb], h), [1.0, 1.0, 1.0]
        if top > zr + 1e-12:
            n = graded_cells(top - zr, h, ratio)
            pts.append(top)
            cells.append(n)
            rts.append(ratio)
        zn = np.asarray(progressive_nodes(pts, cells, rts, field="grid.z"))
        return rn, zn, za, zb
    Rd, H = float(st["domain_radius"]), float(st["domain_half_length"])
    za, zb = -L / 2, L / 2
    r1 = min(Rd, Ro + float(g["refined_length"]))
    rp, rc, rr = [0.0, r1], [max(1, int(round(r1 / h)))], [1.0]
    if Rd > r1 + 1e-12:
        rp.append(Rd)
        rc.append(graded_cells(Rd - r1, h, ratio))
        rr.append(ratio)
    rn = np.asarray(progressive_nodes(rp, rc, rr, field="grid.r"))
    z1 = min(H, zb + float(g["refined_length"]))
    zp = [-z1, za, zb, z1]
    zc = segment_cells([z1 - zb, L, z1 - zb], h)
    zr_ = [1.0, 1.0, 1.0]
    if H > z1 + 1e-12:
        n = graded_cells(H - z1, h, ratio)
        zp = [-H] + zp + [H]
        zc = [n] + zc + [n]
        zr_ = [1.0 / ratio] + zr_ + [ratio]
    zn = np.asarray(progressive_nodes(zp, zc, zr_, field="grid.z"))
    return rn, zn, za, zb


def graded_cells(length, h, ratio):
    """The cell count of a segment of `length` (m) whose cells grow by `ratio` from the
    cell size `h` (m), at least one."""
    if abs(ratio - 1.0) < 1e-9:
        return max(1, int(round(length / h)))
    return max(1, int(round(math.log(1.0 + length * (ratio - 1.0) / h) / math.log(ratio))))


def default_sensors(case):
    """The sensor of a case that names none: sensor 2, ``[r, z]`` (m), on the confinement's
    wall at mid-height, or 89 mm from the axis at mid-length in free field."""
    st = case["setup"]
    if st["kind"] == "semi-confined":
        Rc = 0.5 * float(st["confinement_inner_diameter"])
        return {"sensor2": [Rc, float(st["mid_height"])]}
    return {"sensor2": [0.089, 0.0]}


def sensor_table(case):
    """The case's sensors, ``{name: [r, z]}`` (m): ``sensors``, or the default one."""
    return dict(case["sensors"]) if case["sensors"] else default_sensors(case)
