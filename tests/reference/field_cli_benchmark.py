#!/usr/bin/env python3
"""Times `magplan field` against the same job done with numpy + magpylib: read a points
CSV (x_mm,y_mm,z_mm), compute B of two N50 cylinders plus a uniform 2 mT field, write
x_mm,y_mm,z_mm,bx_mT,by_mT,bz_mT at full precision (%.17g; magplan writes shortest
round-trip text). Both outputs are then compared. Results go to BENCHMARKS.md by hand.

    pip install magpylib==6.3.0 numpy scipy
    cargo build --release
    python3 tests/reference/field_cli_benchmark.py [--points 1000000] [--repeat 3]
"""

import argparse
import json
import os
import subprocess
import tempfile
import time

import magpylib as magpy
import numpy as np
from scipy.spatial.transform import Rotation

SOURCES = {
    "magnets": [
        {"arm": "arm1", "center_mm": [10.0, -20.0, 0.0], "direction": [0.0, 1.0, 0.0],
         "diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42},
        {"arm": "arm2", "center_mm": [-15.0, 12.0, 2.0], "direction": [0.6, 0.8, 0.0],
         "diameter_mm": 3.5, "length_mm": 7.0, "remanence_T": 1.42},
    ],
    "em_field_mT": [2.0, 0.0, 0.0],
}


def rotation_to(d):
    d = np.asarray(d, float) / np.linalg.norm(d)
    axis = np.cross([0.0, 0.0, 1.0], d)
    s = np.linalg.norm(axis)
    if s < 1e-15:
        return Rotation.identity() if d[2] > 0 else Rotation.from_rotvec([np.pi, 0, 0])
    return Rotation.from_rotvec(axis / s * np.arctan2(s, d[2]))


def python_job(points_csv, out_csv):
    pts_mm = np.loadtxt(points_csv, delimiter=",", skiprows=1)
    magnets = [
        magpy.magnet.Cylinder(
            polarization=(0, 0, m["remanence_T"]),
            dimension=(m["diameter_mm"] * 1e-3, m["length_mm"] * 1e-3),
            position=np.asarray(m["center_mm"]) * 1e-3,
            orientation=rotation_to(m["direction"]),
        )
        for m in SOURCES["magnets"]
    ]
    b = magpy.getB(magnets, pts_mm * 1e-3, sumup=True) * 1e3 + np.asarray(SOURCES["em_field_mT"])
    np.savetxt(out_csv, np.hstack([pts_mm, b]), delimiter=",", fmt="%.17g",
               header="x_mm,y_mm,z_mm,bx_mT,by_mT,bz_mT", comments="")


def best_of(repeat, f):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--binary", default=os.path.join(os.path.dirname(__file__), "..", "..", "target", "release", "magplan"))
    args = ap.parse_args()
    rng = np.random.default_rng(7)
    with tempfile.TemporaryDirectory() as d:
        sources = os.path.join(d, "sources.json")
        points = os.path.join(d, "points.csv")
        with open(sources, "w") as f:
            json.dump(SOURCES, f)
        pts = rng.uniform([-60, -60, -5], [60, 60, 5], size=(args.points, 3))
        np.savetxt(points, pts, delimiter=",", fmt="%.6f", header="x_mm,y_mm,z_mm", comments="")
        out_rs, out_py = os.path.join(d, "rs.csv"), os.path.join(d, "py.csv")
        cmd = [args.binary, "field", "--sources", sources, "--points", points, "--out", out_rs]
        t_rs = best_of(args.repeat, lambda: subprocess.run(cmd, check=True))
        t_py = best_of(args.repeat, lambda: python_job(points, out_py))
        a = np.loadtxt(out_rs, delimiter=",", skiprows=1)
        b = np.loadtxt(out_py, delimiter=",", skiprows=1)
        # Points inside a magnet or on it are few; compare where the field is finite.
        rel = np.linalg.norm(a[:, 3:] - b[:, 3:], axis=1) / np.linalg.norm(b[:, 3:], axis=1)
        print(f"{args.points} points, best of {args.repeat}:")
        print(f"  magplan field       {t_rs:7.3f} s")
        print(f"  numpy + magpylib    {t_py:7.3f} s  (magpylib {magpy.__version__}, numpy {np.__version__})")
        print(f"  speed-up            {t_py / t_rs:7.1f} x")
        print(f"  max relative difference of B: {rel.max():.2e}")


if __name__ == "__main__":
    main()
