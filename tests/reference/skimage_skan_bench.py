"""Times the peer pipeline on the shipped default phantom: scikit-image skeletonize +
skan skeleton graph (the figure BENCHMARKS.md compares magplan's extractor with).

    pip install scikit-image skan
    python3 tests/reference/skimage_skan_bench.py [phantoms/serpentine.png]

Measures thread CPU time (time.thread_time, like the Rust bench), on one thread, thresholding (Otsu), skeletonize, and skan's Skeleton graph +
summarize, i.e. image to skeleton graph (no sub-pixel refinement, no walls). Also counts
the skeleton's end points, to show the spurs the noisy photo leaves.
"""
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from skimage import io, filters, morphology  # noqa: E402
from skan import Skeleton, summarize  # noqa: E402


def lumen(gray):
    mask = gray > filters.threshold_otsu(gray)
    return ~mask if mask.mean() > 0.5 else mask


def pipeline(gray):
    mask = lumen(gray)
    skel = morphology.skeletonize(mask)
    graph = Skeleton(skel)
    summary = summarize(graph, separator="_")
    return skel, summary


def best_of(fn, n=15):
    times = []
    for _ in range(n):
        t0 = time.thread_time()
        fn()
        times.append(time.thread_time() - t0)
    times.sort()
    return times[len(times) // 2], times[0]


def main():
    paths = sys.argv[1:] or ["phantoms/serpentine.png", "phantoms/photo.jpg"]
    for path in paths:
        gray = io.imread(path, as_gray=True)
        pipeline(gray)  # warm up numba in skan
        median, best = best_of(lambda: pipeline(gray))
        skel, summary = pipeline(gray)
        ends = int((summary["branch_type"] == 1).sum() * 1 + (summary["branch_type"] == 0).sum() * 2)
        print(f"{path}: {gray.shape[1]}x{gray.shape[0]} px: median {median * 1e3:.1f} ms "
              f"(best {best * 1e3:.1f} ms), {len(summary)} branches, ~{ends} free ends")
        mask = lumen(gray)
        median, _ = best_of(lambda: morphology.skeletonize(mask))
        print(f"  skeletonize alone: median {median * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
