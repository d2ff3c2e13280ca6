#!/usr/bin/env python3
"""Checks the PNGs the notebooks wrote (issue #7): every pattern given matches at least one file
in FIGURE_DIR, and every PNG there is readable and not blank (more than a few distinct pixel
values, not one flat colour).

usage: check_figures.py FIGURE_DIR PATTERN...   (e.g. 'pairwise_*.png')
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import numpy as np  # noqa: E402

MIN_DISTINCT = 16  # a plotted figure has hundreds; a blank canvas has 1


def check(path):
    image = mpimg.imread(path)
    if image.ndim != 3 or image.shape[0] < 50 or image.shape[1] < 50:
        return f"unexpected shape {image.shape}"
    pixels = image.reshape(-1, image.shape[2])
    distinct = len(np.unique(pixels, axis=0))
    if distinct < MIN_DISTINCT:
        return f"blank: {distinct} distinct pixel values"
    if float(pixels[:, :3].std()) < 0.02:
        return f"nearly flat: std {pixels[:, :3].std():.4f}"
    return None


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    folder = Path(argv[0])
    failures = []
    for pattern in argv[1:]:
        if not sorted(folder.glob(pattern)):
            failures.append(f"{folder}/{pattern}: no such figure")
    pngs = sorted(folder.glob("*.png"))
    for png in pngs:
        problem = check(png)
        print(f"{png.name}: {problem or 'ok'}")
        if problem:
            failures.append(f"{png}: {problem}")
    for failure in failures:
        print("FAIL", failure, file=sys.stderr)
    print(f"{len(pngs)} figures, {len(failures)} problems")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
