"""Where the water's kinetic energy is, at each field snapshot of a semi-confined run.

Splits the fluid kinetic energy (sum of 1/2 rho |u|^2 dV over the water, J) between the
confinement's column above the tube (z > top cap), the water level with the tube (between
the caps, r < confinement radius) and the closed end below it, and gives the column's mean
axial speed 5 cm above the tube (m/s). It tests the cause of a water-hammer peak: if the
column holds most of the energy, the peak is the arrest of the column, ``rho c u``, and
the near-field details of the axisymmetric model (the equivalent radius) cannot change it
much. JSON lines on stdout.

    python benchmarks/kinetic_partition.py runs/experiment/results.h5
"""

from __future__ import annotations

import argparse
import json
import tomllib

import h5py
import numpy as np


def partition(path):
    from jaximplode.cases import implosion_kind as IK

    with h5py.File(path, "r") as f:
        case = tomllib.loads(f.attrs["case"])
        ts = f["fields/time"][:]
        rho = f["fields/density"][:]
        u = f["fields/velocity"][:]
        phi = f["fields/volume_fraction/water"][:]
    if case["setup"]["kind"] != "semi-confined":
        raise SystemExit("kinetic_partition: a semi-confined run is needed")
    rn, zn, za, zb = (np.asarray(a) for a in IK.fluid_nodes(case))
    ring = np.pi * (rn[1:] ** 2 - rn[:-1] ** 2)
    V = ring[:, None] * np.diff(zn)[None, :]
    rc, zc = 0.5 * (rn[1:] + rn[:-1]), 0.5 * (zn[1:] + zn[:-1])
    Rc = 0.5 * float(case["setup"]["confinement_inner_diameter"])
    inside = np.broadcast_to(rc[:, None] <= Rc, V.shape)
    regions = {
        "column_above": inside & (zc[None, :] > zb),
        "level_with_tube": inside & (zc[None, :] >= za) & (zc[None, :] <= zb),
        "closed_end_below": inside & (zc[None, :] < za),
    }
    j = int(np.searchsorted(zc, float(zb) + 0.05))
    m = rc <= Rc
    out = []
    for k, t in enumerate(ts):
        wet = phi[k] > 0
        ke = np.where(wet, 0.5 * rho[k] * np.sum(u[k] ** 2, -1) * V * phi[k], 0.0)
        ke = np.nan_to_num(ke)
        q = np.nansum(np.where(wet[m, j], u[k][m, j, 1] * phi[k][m, j], 0.0) * ring[m])
        row = {"t_s": float(t), "kinetic_J": float(ke.sum())}
        row |= {f"{n}_J": float(ke[r].sum()) for n, r in regions.items()}
        row["column_speed_m_s"] = float(q / (np.pi * Rc**2))
        out.append(row)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("results")
    for row in partition(ap.parse_args().results):
        print(json.dumps(row))


if __name__ == "__main__":
    main()
