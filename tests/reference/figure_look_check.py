#!/usr/bin/env python3
"""The look of analyze --figures' figures (notebooks/report_figures.py), on a report of a small
synth dump whose 37 timesteps are 0.023 ... 0.977 and whose task names are long:

* one colour convention: a hinge loss gets the same colour in the separability heatmap and in the
  pairwise matrix (the colour each figure's image maps it to), and 0 (separable) is the dark end;
* no two tick labels of an axis overlap, no two titles (panel titles, the figure's title) overlap,
  and no text leaves the figure (the 37 timestep labels are thinned, the long names wrapped);
* no made-up data: without measured outcomes the script writes no steerability figure and no table.

usage: figure_look_check.py CLI SOURCE_DIR WORK_DIR
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

CLI, SOURCE, WORK = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
sys.path.insert(0, str(SOURCE / "notebooks"))
os.environ.setdefault("MPLCONFIGDIR", str(WORK / "mpl"))
import report_figures as figures  # noqa: E402
from matplotlib.image import AxesImage  # noqa: E402

TIMESTEPS = np.linspace(0.023, 0.977, 37)
NAMES = ["pick up the red cup and put it on the plate", "open the top drawer of the cabinet all the way",
         "push the green button twice"]
failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what)
    if not condition:
        failures.append(what)


def make_report():
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    dump, report = WORK / "look.h5", WORK / "report"
    subprocess.run([CLI, "synth", "-o", dump, "--n-tasks", "3", "--n-layers", "16", "--n-timesteps", "37", "--pairs", "6",
                    "--dim", "24", "--groups", "0,1"], check=True, stdout=subprocess.DEVNULL)
    with h5py.File(dump, "r+") as f:
        f["timesteps"][...] = TIMESTEPS
        for perturbation in f["perturbations"].values():
            for i, name in enumerate(NAMES):
                perturbation.move(f"task_{i}", name)
    subprocess.run([CLI, "analyze", dump, "-o", report, "--permutations", "0", "--rule", "threshold"], check=True, stdout=subprocess.DEVNULL)
    return report


def boxes(texts, renderer):
    return [(t.get_text(), t.get_window_extent(renderer)) for t in texts if t.get_visible() and t.get_text().strip()]


def overlapping(items):
    return [(a, b) for i, (a, box_a) in enumerate(items) for b, box_b in items[i + 1:] if box_a.overlaps(box_b)]


def check_layout(name, fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    page = fig.bbox
    titles = boxes([ax.title for ax in fig.axes] + ([fig._suptitle] if fig._suptitle else []), renderer)
    check(not overlapping(titles), f"{name}: no two titles overlap {overlapping(titles)[:2]}")
    texts = list(titles)
    for ax in fig.axes:
        if ax.name == "3d":
            continue
        for along, labels in (("x", ax.get_xticklabels()), ("y", ax.get_yticklabels())):
            ticks = boxes(labels, renderer)
            check(not overlapping(ticks), f"{name}: no two {along} tick labels overlap ({len(ticks)} labels) {overlapping(ticks)[:2]}")
            texts += ticks
        texts += boxes([ax.xaxis.label, ax.yaxis.label], renderer)
    outside = [text for text, box in texts if box.x0 < page.x0 - 1 or box.x1 > page.x1 + 1 or box.y0 < page.y0 - 1 or box.y1 > page.y1 + 1]
    check(not outside, f"{name}: every title, tick label and axis label inside the figure {outside[:3]}")


def image_of(fig):
    return next(artist for ax in fig.axes for artist in ax.get_children() if isinstance(artist, AxesImage))


report = make_report()
drawn = dict(figures.separability_figures(report) + figures.pairwise_figures(report))
heatmap = drawn["separability_heatmap_synthetic-wam_camera.png"]
pairwise = drawn["pairwise_synthetic-wam_camera.png"]
for name, fig in drawn.items():
    check_layout(name, fig)

# The 37 timesteps: thinned to a readable subset, first one kept, labels as written.
labels = [t.get_text() for t in heatmap.axes[0].get_xticklabels()]
check(2 <= len(labels) < len(TIMESTEPS) and labels[0] == "0.023", f"heatmap timestep labels thinned, from 0.023: {labels}")

# One colour per hinge loss in both figures, separable (0) dark.
values = np.linspace(0, 1, 11)
heat, pair = image_of(heatmap).to_rgba(values), image_of(pairwise).to_rgba(values)
check(np.allclose(heat, pair), "a hinge loss has the same colour in the heatmap and in the pairwise matrix")
luminance = lambda rgba: 0.2126 * rgba[..., 0] + 0.7152 * rgba[..., 1] + 0.0722 * rgba[..., 2]  # noqa: E731
check(luminance(heat[0]) < luminance(heat[-1]) - 0.3, "separable (hinge loss 0) is the dark end of the scale")

# The script, as analyze runs it: no outcomes, no steerability figure, nothing but the figures.
out = WORK / "figures"
run = subprocess.run([sys.executable, SOURCE / "notebooks" / "report_figures.py", report, out], capture_output=True, text=True)
check(run.returncode == 0, f"report_figures.py ran ({run.stderr.strip().splitlines()[-1:]})")
written = sorted(p.name for p in out.iterdir())
check(written == sorted(drawn), f"without outcomes it writes the separability and pairwise figures only: {written}")

print(f"{len(failures)} failures")
sys.exit(1 if failures else 0)
