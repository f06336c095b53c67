#!/usr/bin/env python3
"""Writes tests/data/field_magpylib.csv: the B field of axially magnetised cylinders
computed by magpylib (an independent implementation), for tests/field_reference.rs.

    pip install magpylib==6.3.0 numpy scipy
    python3 tests/reference/field_magpylib.py

Conventions: magpylib works in SI (m, T); `polarization` J = B_r along the magnet's axis,
and its B inside a magnet includes J (B = µ0 H + J), as magplan's does. magpylib returns
zero on the rim circle; it has no such point here. Its radial field loses digits near the
axis (cel(k,1,1,-1) by direct cancellation), so near-axis points are kept at ρ ≥ 1e-2 a;
points exactly on the axis are checked against the closed form in the unit tests instead.
Output: mm and T, full precision (repr).
"""

import csv
import os

import magpylib as magpy
import numpy as np
from scipy.spatial.transform import Rotation

rng = np.random.default_rng(20240611)

# (center_mm, direction, diameter_mm, length_mm, remanence_T)
POSES = [
    ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 3.5, 7.0, 1.42),
    ((10.0, -20.0, 0.0), (0.0, 1.0, 0.0), 3.5, 7.0, 1.42),
    ((-35.0, 12.5, 4.0), (0.3, -0.5, 0.8), 3.5, 7.0, 1.42),
    ((2.0, 3.0, -1.0), (-1.0, 0.2, 0.0), 10.0, 2.0, 1.2),
    ((0.0, 0.0, 5.0), (0.0, 0.0, -1.0), 2.0, 20.0, 1.32),
]


def rotation_to(direction):
    """A rotation taking +z to `direction`."""
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s = np.linalg.norm(axis)
    if s < 1e-15:
        return Rotation.identity() if d[2] > 0 else Rotation.from_rotvec([np.pi, 0.0, 0.0])
    return Rotation.from_rotvec(axis / s * np.arctan2(s, d @ z))


def local_points(a, b):
    """Points in the magnet frame (z along the axis), in mm, with a label."""
    pts = []
    # outside: random directions, 1.2 to 10 times the half-size
    size = np.hypot(a, b)
    for _ in range(25):
        v = rng.normal(size=3)
        v *= size * rng.uniform(1.2, 10.0) / np.linalg.norm(v)
        pts.append(("outside", v))
    # inside: uniform in the cylinder, away from the axis
    for _ in range(12):
        r = a * np.sqrt(rng.uniform(1e-4, 0.98))
        phi = rng.uniform(0, 2 * np.pi)
        pts.append(("inside", np.array([r * np.cos(phi), r * np.sin(phi), rng.uniform(-0.98, 0.98) * b])))
    # close to the axis (magpylib is accurate to ρ ~ 1e-2 a)
    for z in (-3.0 * b, -0.5 * b, 0.0, 0.9 * b, 1.5 * b):
        pts.append(("near_axis", np.array([0.02 * a, 0.0, z])))
    # near the rim: distances 1e-2 .. 1e-6 a in several directions of the (ρ, z) plane
    for d in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        for ang in (0.3, 1.2, 2.5, 4.0, 5.5):
            rho = a + d * a * np.cos(ang)
            z = b + d * a * np.sin(ang)
            phi = rng.uniform(0, 2 * np.pi)
            pts.append(("near_rim", np.array([rho * np.cos(phi), rho * np.sin(phi), z if ang < 3 else -z])))
    # just off the side and the faces
    for d in (1e-3, -1e-3, 1e-6, -1e-6):
        pts.append(("near_side", np.array([a * (1 + d), 0.0, 0.3 * b])))
        pts.append(("near_face", np.array([0.4 * a, 0.3 * a, b * (1 + d)])))
    return pts


def main():
    out = os.path.join(os.path.dirname(__file__), "..", "data", "field_magpylib.csv")
    rows = []
    for center, direction, dia, length, br in POSES:
        rot = rotation_to(direction)
        magnet = magpy.magnet.Cylinder(
            polarization=(0.0, 0.0, br),
            dimension=(dia * 1e-3, length * 1e-3),
            position=np.asarray(center) * 1e-3,
            orientation=rot,
        )
        labels, local = zip(*local_points(dia / 2, length / 2))
        world = rot.apply(np.array(local)) + np.asarray(center)
        b = magnet.getB(world * 1e-3)
        for label, p, bb in zip(labels, world, b):
            rows.append([label, *center, *direction, dia, length, br, *p, *bb])
    with open(out, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["kind", "cx_mm", "cy_mm", "cz_mm", "dx", "dy", "dz", "diameter_mm", "length_mm",
                    "remanence_T", "x_mm", "y_mm", "z_mm", "bx_T", "by_T", "bz_T"])
        for r in rows:
            w.writerow([r[0]] + [repr(float(v)) for v in r[1:]])
    print(f"wrote {len(rows)} rows to {os.path.normpath(out)} (magpylib {magpy.__version__})")


if __name__ == "__main__":
    main()
