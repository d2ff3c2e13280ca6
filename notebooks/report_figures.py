#!/usr/bin/env python3
"""The report's figures (paper Figs. 2, 3 and 7) drawn from the files `wam-separability analyze
FILE... -o DIR` writes: the one drawing code behind `analyze --figures` (this file run as a script:
one Python process, matplotlib Agg, no notebook kernel) and behind separability.ipynb,
pairwise.ipynb and steerability.ipynb, which import it (notebooks/README.md).

usage: report_figures.py REPORT_DIR FIGURE_DIR

Draws, in this order, the separability figures (separability_scatter_*.png, separability_heatmap_*.png),
the pairwise matrices (pairwise_*.png) and, only where the tool matched measured outcomes
(predict_outcomes.csv, predict_calibration.csv), steerability.png: no outcomes, no figure, never
made-up data. On the first part that fails it prints the traceback and, as the last line,
"PART: ExceptionType: message", and exits 1 (analyze then exits 4, writing nothing but that log).

The look, the same in every figure:
* one colour scale for a hinge loss, HINGE_CMAP over [0, 1] (HINGE_NORM): 0 = separable is dark,
  ~1 = not separable is light, in the heatmaps and in the pairwise matrices alike;
* tick labels thinned to every k-th where all of them would not fit side by side (e.g. 37
  timesteps at 0.023 ... 0.977), so that no two overlap;
* panel titles wrapped to their panel's width, so that neighbouring titles do not collide.
"""
import csv
import math
import multiprocessing
import os
import sys
import textwrap
import traceback
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: figures are saved as PNG, not shown in a window
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.font_manager import FontProperties  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from mpl_toolkits import mplot3d  # noqa: E402,F401  (the "3d" projection, imported once before the workers fork)

HINGE_CMAP = "viridis"
HINGE_NORM = Normalize(vmin=0.0, vmax=1.0, clip=True)  # a hinge loss of the SVM optimum lies in [0, 1]
HINGE_LABEL = "hinge loss (0 = separable, dark)"
TICK_GAP = 1.3  # a kept tick label's room: at least 1.3 times its extent
DPI = 100


def slug(*parts):
    return "_".join("".join(c if c.isalnum() or c in "-._" else "-" for c in str(p)) for p in parts)


def read_csv(path):
    """The rows of one of the tool's CSVs (plain tables; their options are in the JSON beside them), as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def unique(values):
    """The distinct values in the order they first appear."""
    return list(dict.fromkeys(values))


def number(text):
    return float(text) if text not in ("", "none", "nan") else math.nan


def new_figure(width, height):
    """A Figure of width x height inches on an Agg canvas, laid out by hand (no layout engine, no
    bbox_inches="tight": one draw per figure) and without pyplot (no global state, nothing to close)."""
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


# --- the look: text measured before drawing, panels placed in inches -----------------------------

TICK_SIZE, LABEL_SIZE, TITLE_SIZE, SUPTITLE_SIZE = 8, 9, 10, 12  # points
PAD = 0.08  # inches between neighbouring texts and panels
_renderer = None


def text_size(text, size):
    """(width, height) in inches of a text at `size` points, measured with the Agg renderer that draws it."""
    global _renderer
    if _renderer is None:
        _renderer = RendererAgg(8, 8, DPI)
    lines = str(text).split("\n")
    font = FontProperties(size=size)
    widths = [_renderer.get_text_width_height_descent(line or " ", font, ismath=False)[0] for line in lines]
    return max(widths) / DPI, len(lines) * 1.2 * size / 72  # matplotlib's line spacing is 1.2


def wrapped(text, width, size):
    """`text`'s lines each broken further (at spaces, else inside a word) so that none is wider than `width` inches."""
    out = []
    for line in str(text).split("\n"):
        if text_size(line, size)[0] <= width:
            out.append(line)
            continue
        for columns in range(len(line) - 1, 0, -1):
            pieces = textwrap.wrap(line, columns)
            if columns == 1 or all(text_size(piece, size)[0] <= width for piece in pieces):
                out += pieces
                break
    return "\n".join(out)


def every_kth(labels, cell, size, along):
    """The step k of the tick labels to keep (every k-th) so that neighbouring labels, `cell` inches
    apart, keep a gap: their extent along the axis times TICK_GAP fits k cells."""
    extent = max((text_size(label, size)[0 if along == "x" else 1] for label in labels), default=0.0)
    return max(1, math.ceil(TICK_GAP * extent / cell)) if cell > 0 else max(1, len(labels))


def set_ticks(ax, along, labels, cell, rotation=0):
    """Ticks at 0, 1, ... on `along`, labelled with every k-th label only (every_kth), so that no two overlap."""
    extent_along = "y" if (along == "x") == (rotation == 90) else "x"  # a label turned 90 degrees spans its height
    step = every_kth(labels, cell, TICK_SIZE, extent_along)
    positions = list(range(0, len(labels), step))
    chosen = [labels[i] for i in positions]
    if along == "x":
        ax.set_xticks(positions, chosen, fontsize=TICK_SIZE, rotation=rotation)
    else:
        ax.set_yticks(positions, chosen, fontsize=TICK_SIZE, rotation=rotation)


def add_panel(fig, left, bottom, width, height, **options):
    """An axes at (left, bottom) of size width x height, all in inches from the figure's lower left corner."""
    w, h = fig.get_size_inches()
    return fig.add_axes((left / w, bottom / h, width / w, height / h), **options)


def save_all(figures, figure_dir):
    """Saves (name, Figure) pairs as PNGs in figure_dir; returns their paths."""
    figure_dir = Path(figure_dir)
    figure_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures:
        path = figure_dir / name
        fig.savefig(path, dpi=DPI)
        paths.append(path)
    return paths


# --- Fig. 2: separability ------------------------------------------------------------------------


def load_separability(report_dir):
    """separability.h5's rows (model, perturbation, task, layer, timestep, hinge_loss, b, w) and projected points."""
    import h5py

    with h5py.File(Path(report_dir) / "separability.h5", "r") as f:
        rows = f["rows"]
        text = lambda name: [v.decode() if isinstance(v, bytes) else str(v) for v in rows[name][()]]  # noqa: E731
        table = {"model": text("model"), "perturbation": text("perturbation"), "task": text("task"),
                 "layer": rows["layer"][()], "timestep": rows["timestep"][()].astype(float),
                 "hinge_loss": rows["hinge_loss"][()].astype(float), "b": rows["b"][()].astype(float)}
        table["w"] = np.atleast_2d(rows["w"][()]).reshape(len(table["model"]), -1).astype(float)
        table["points"], table["labels"], table["offsets"] = f["points"][()], f["labels"][()], f["point_offsets"][()]
    return table


def _block_means(table, index):
    """Per layer (ascending), the hinge loss averaged over the timesteps of the rows `index`: report.md's numbers."""
    layers = table["layer"][index]
    losses = table["hinge_loss"][index]
    return {int(layer): float(losses[layers == layer].mean()) for layer in np.unique(layers)}


def _plane(ax, wv, b, pts):
    # w . x + b = 0, solved for the coordinate with the largest |w| and clipped to the points' box.
    k = int(np.argmax(np.abs(wv)))
    if abs(wv[k]) < 1e-12:
        return
    others = [i for i in range(3) if i != k]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    u, v = np.meshgrid(np.linspace(lo[others[0]], hi[others[0]], 10), np.linspace(lo[others[1]], hi[others[1]], 10))
    z = -(b + wv[others[0]] * u + wv[others[1]] * v) / wv[k]
    z[(z < lo[k] - 0.5) | (z > hi[k] + 0.5)] = np.nan
    grid = [None] * 3
    grid[others[0]], grid[others[1]], grid[k] = u, v, z
    ax.plot_surface(*grid, alpha=0.25, color="grey")


def scatter_figure(table, model, perturbation, task, timestep=None):
    """The D+ / D- points on the top-3 PCA directions with the SVM plane, for the first, best and final block of a task."""
    names = np.array([(m, p, t) == (model, perturbation, task) for m, p, t in zip(table["model"], table["perturbation"], table["task"])])
    index = np.flatnonzero(names)
    assert len(index), f"no rows for {model} / {perturbation} / {task}"
    per_layer = _block_means(table, index)
    if timestep is None:
        timestep = table["timestep"][index[np.argmin(table["hinge_loss"][index])]]
    layers = list(per_layer)
    blocks = {"first": layers[0], "best": min(per_layer, key=per_layer.get), "final": layers[-1]}
    width, height, gap = 4.6, 4.2, 0.3  # one panel
    rows = []
    for name, layer in blocks.items():
        at = index[(table["layer"][index] == layer) & (table["timestep"][index] == timestep)]
        assert len(at), f"{model} / {perturbation} / {task}: no row at layer {layer}, t = {timestep:g}"
        rows.append(int(at[0]))
    titles = [wrapped(f"{name} block: layer {layer}\nhinge loss {per_layer[layer]:.3f} (mean over t); "
                      f"at t = {timestep:g}: {table['hinge_loss'][r]:.3f}", width, TITLE_SIZE)
              for (name, layer), r in zip(blocks.items(), rows)]
    suptitle = f"{model} / {perturbation} / {task}: points at t = {timestep:g}"
    total = 3 * width + 2 * gap + 2 * PAD + 0.3  # and room for the last panel's PC3 label
    suptitle = wrapped(suptitle, total - 2 * PAD, SUPTITLE_SIZE)
    title_height = max(text_size(t, TITLE_SIZE)[1] for t in titles)
    top = PAD + text_size(suptitle, SUPTITLE_SIZE)[1] + PAD + title_height + PAD
    fig = new_figure(total, top + height + PAD)
    for i, ((name, layer), r, title) in enumerate(zip(blocks.items(), rows, titles)):
        pts = table["points"][table["offsets"][r]:table["offsets"][r + 1]].astype(float)
        if pts.shape[1] < 3:
            pts = np.pad(pts, ((0, 0), (0, 3 - pts.shape[1])))
        lab = table["labels"][table["offsets"][r]:table["offsets"][r + 1]]
        wv = np.pad(table["w"][r], (0, max(0, 3 - len(table["w"][r]))))[:3]
        ax = add_panel(fig, PAD + i * (width + gap), PAD, width, height, projection="3d")
        ax.scatter(*pts[lab > 0].T, c="tab:blue", s=18, label="D+")
        ax.scatter(*pts[lab < 0].T, c="tab:red", s=18, label="D−")
        _plane(ax, wv, table["b"][r], pts)
        ax.set_title(title, fontsize=TITLE_SIZE)
        ax.set_xlabel("PC1", fontsize=LABEL_SIZE), ax.set_ylabel("PC2", fontsize=LABEL_SIZE), ax.set_zlabel("PC3", fontsize=LABEL_SIZE)
        ax.tick_params(labelsize=TICK_SIZE)
        ax.legend(loc="upper left", fontsize=TICK_SIZE)
    fig.suptitle(suptitle, fontsize=SUPTITLE_SIZE, y=1 - PAD / fig.get_size_inches()[1], va="top")
    return f"separability_scatter_{slug(model, perturbation, task)}.png", fig


def heatmap_figure(table, model, perturbation):
    """The hinge loss over layers x timesteps, one panel per task, on the one hinge-loss colour scale."""
    index = np.flatnonzero([(m, p) == (model, perturbation) for m, p in zip(table["model"], table["perturbation"])])
    tasks = unique(table["task"][i] for i in index)
    layers = np.unique(table["layer"][index])
    timesteps = np.unique(table["timestep"][index])
    cols = min(5, len(tasks))
    nrows = (len(tasks) + cols - 1) // cols
    width, height = 2.4, 1.8  # one panel
    x_labels = [f"{t:g}" for t in timesteps]
    y_labels = [str(int(layer)) for layer in layers]
    titles = [wrapped(task, width, TITLE_SIZE) for task in tasks]
    tick_height = text_size("0", TICK_SIZE)[1]
    label_height = text_size("timestep", LABEL_SIZE)[1]
    left = PAD + label_height + PAD + max(text_size(label, TICK_SIZE)[0] for label in y_labels) + PAD
    below = PAD + tick_height + label_height + PAD  # under a panel: its tick labels and axis label
    row_titles = [max(text_size(t, TITLE_SIZE)[1] for t in titles[r * cols:(r + 1) * cols]) + PAD for r in range(nrows)]
    colourbar = 2 * PAD + 0.15 + PAD + tick_height * 3 + label_height + PAD  # gap, bar, its ticks and label
    grid_width = cols * width + (cols - 1) * 2 * PAD
    suptitle = wrapped(f"{model} / {perturbation}: hinge loss over layers × timesteps", left + grid_width + colourbar - 2 * PAD, SUPTITLE_SIZE)
    top = PAD + text_size(suptitle, SUPTITLE_SIZE)[1] + PAD
    total_height = top + sum(row_titles) + nrows * (height + below)
    fig = new_figure(left + grid_width + colourbar, total_height)
    image, panels = None, []
    y = total_height - top
    for r in range(nrows):
        y -= row_titles[r] + height
        for c in range(cols):
            i = r * cols + c
            if i >= len(tasks):
                break
            ax = add_panel(fig, left + c * (width + 2 * PAD), y, width, height)
            grid = np.full((len(layers), len(timesteps)), np.nan)
            for k in index:
                if table["task"][k] == tasks[i]:
                    grid[np.searchsorted(layers, table["layer"][k]), np.searchsorted(timesteps, table["timestep"][k])] = table["hinge_loss"][k]
            image = ax.imshow(grid, aspect="auto", origin="lower", cmap=HINGE_CMAP, norm=HINGE_NORM, interpolation="nearest")
            ax.set_title(titles[i], fontsize=TITLE_SIZE)
            set_ticks(ax, "x", x_labels, width / len(timesteps))
            ax.set_xlabel("timestep", fontsize=LABEL_SIZE, labelpad=1)
            if c == 0:  # one layer scale for the row: its labels at the left only
                set_ticks(ax, "y", y_labels, height / len(layers))
                ax.set_ylabel("layer", fontsize=LABEL_SIZE, labelpad=2)
            else:
                ax.set_yticks([])
            panels.append(ax)
        y -= below
    bar = add_panel(fig, left + grid_width + 2 * PAD, total_height - top - row_titles[0] - height, 0.15, height)
    fig.colorbar(image, cax=bar).set_label(HINGE_LABEL, fontsize=LABEL_SIZE)
    bar.tick_params(labelsize=TICK_SIZE)
    fig.suptitle(suptitle, fontsize=SUPTITLE_SIZE, y=1 - PAD / total_height, va="top")
    return f"separability_heatmap_{slug(model, perturbation)}.png", fig


def separability_jobs(report_dir, task=None, model=None, perturbation=None, timestep=None):
    """Per model x perturbation: the scatter of its most separable task (or `task`; its best cell's
    timestep, or `timestep`), then per model x perturbation the heatmaps of every task. Returns one
    function per figure, each returning (file name, Figure)."""
    table = load_separability(report_dir)
    chosen = [(m, p) for m, p in unique(zip(table["model"], table["perturbation"]))
              if (model is None or m == model) and (perturbation is None or p == perturbation)]
    jobs = []
    for m, p in chosen:
        index = np.flatnonzero([(a, b) == (m, p) for a, b in zip(table["model"], table["perturbation"])])
        shown = task
        if shown is None:
            lowest = {}
            for t in unique(table["task"][i] for i in index):
                rows = index[[table["task"][i] == t for i in index]]
                lowest[t] = min(_block_means(table, rows).values())
            shown = min(lowest, key=lowest.get)
        jobs.append(lambda m=m, p=p, shown=shown: scatter_figure(table, m, p, shown, timestep))
    jobs += [lambda m=m, p=p: heatmap_figure(table, m, p) for m, p in chosen]
    return jobs


def separability_figures(report_dir, **choice):
    """separability_jobs' figures: (file name, Figure) pairs."""
    return [job() for job in separability_jobs(report_dir, **choice)]


# --- Fig. 3: pairwise ----------------------------------------------------------------------------


def load_pairwise(report_dir):
    """The summary the groups were formed on (groups.json), its matrix rows (pairwise_SUMMARY.csv) and groups.csv's rows."""
    import json

    report_dir = Path(report_dir)
    with open(report_dir / "groups.json", encoding="utf-8") as f:
        summary = json.load(f)["options"].get("summary", "best-cell")
    return summary, read_csv(report_dir / f"pairwise_{summary}.csv"), read_csv(report_dir / "groups.csv")


def group_members(groups, model, perturbation):
    """The groups of one model x perturbation in group order: (source task, [member tasks])."""
    found = {}
    for row in groups:
        if (row["model"], row["perturbation"]) == (model, perturbation):
            found.setdefault(int(row["group"]), (row["source_task"], []))[1].append(row["task"])
    return [found[g] for g in sorted(found)]


def grouping_lines(groups):
    """The grouping table as text: per model / perturbation, "source -> members"."""
    lines = []
    for model, perturbation in unique((r["model"], r["perturbation"]) for r in groups):
        lines.append(f"{model} / {perturbation}:")
        lines += [f"  {source} -> {', '.join(members)}" for source, members in group_members(groups, model, perturbation)]
    return lines


def pairwise_figure(summary, matrix, groups, model, perturbation):
    """The task x task matrix of pooled hinge losses, tasks ordered by group, each group outlined."""
    rows = [r for r in matrix if (r["model"], r["perturbation"]) == (model, perturbation)]
    in_groups = [members for _, members in group_members(groups, model, perturbation)]
    order = [t for members in in_groups for t in members]
    order += [t for t in unique(r["task_a"] for r in rows) if t not in order]
    at = {t: i for i, t in enumerate(order)}
    grid = np.full((len(order), len(order)), np.nan)
    for r in rows:
        if r["task_a"] in at and r["task_b"] in at:
            grid[at[r["task_a"]], at[r["task_b"]]] = number(r["pooled_hinge_loss"])
    cell = 0.5  # inches per task
    side = max(2.5, cell * len(order))
    names = max(text_size(t, TICK_SIZE)[0] for t in order)
    tick_height = text_size("0", TICK_SIZE)[1]
    label_height = text_size("x", LABEL_SIZE)[1]
    left = bottom = PAD + names + PAD
    colourbar = 2 * PAD + 0.15 + PAD + 3 * tick_height + label_height + PAD
    title = wrapped(f"{model} / {perturbation}: pairwise hinge loss, groups outlined", left + side + colourbar - 2 * PAD, TITLE_SIZE + 1)
    top = PAD + text_size(title, TITLE_SIZE + 1)[1] + PAD
    fig = new_figure(left + side + colourbar, bottom + side + top)
    ax = add_panel(fig, left, bottom, side, side)
    image = ax.imshow(grid, cmap=HINGE_CMAP, norm=HINGE_NORM, interpolation="nearest")
    start = 0
    for members in in_groups:
        ax.add_patch(Rectangle((start - 0.5, start - 0.5), len(members), len(members), fill=False, ec="tab:red", lw=2.5))
        start += len(members)
    for i in range(len(order)):
        for j in range(len(order)):
            if np.isfinite(grid[i, j]):  # light text on the dark (separable) end of the scale
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=6,
                        color="white" if HINGE_NORM(grid[i, j]) < 0.5 else "black")
    set_ticks(ax, "x", order, side / len(order), rotation=90)
    set_ticks(ax, "y", order, side / len(order))
    bar = add_panel(fig, left + side + 2 * PAD, bottom, 0.15, side)
    fig.colorbar(image, cax=bar).set_label(f"pooled {HINGE_LABEL} ({summary})", fontsize=LABEL_SIZE)
    bar.tick_params(labelsize=TICK_SIZE)
    fig.suptitle(title, fontsize=TITLE_SIZE + 1, y=1 - PAD / fig.get_size_inches()[1], va="top")
    return f"pairwise_{slug(model, perturbation)}.png", fig


def pairwise_jobs(report_dir):
    """One pairwise matrix per model x perturbation: one function per figure, each returning (file name, Figure)."""
    summary, matrix, groups = load_pairwise(report_dir)
    return [lambda m=m, p=p: pairwise_figure(summary, matrix, groups, m, p) for m, p in unique((r["model"], r["perturbation"]) for r in matrix)]


def pairwise_figures(report_dir):
    """pairwise_jobs' figures: (file name, Figure) pairs."""
    return [job() for job in pairwise_jobs(report_dir)]


# --- Fig. 7: steerability ------------------------------------------------------------------------

KEYS = ("model", "perturbation", "source_task", "target_task")


def load_outcomes(report_dir, outcomes_file=None, cases_file=None):
    """The cases with measured outcomes and the tool's statistics: predict_outcomes.csv and
    predict_calibration.csv where analyze / predict --outcomes wrote them (statistics: their rows),
    else `outcomes_file` (model, perturbation, source_task, target_task, success_unsteered,
    success_steered) matched to `cases_file` (the form of pairwise_pairs.csv; statistics: None).
    Returns (cases, statistics), cases a list of dicts with model, hinge_loss and gain; (None, None)
    when there are no measured outcomes: there is then no figure (never made-up outcomes)."""
    report_dir = Path(report_dir)
    matched, calibration = report_dir / "predict_outcomes.csv", report_dir / "predict_calibration.csv"
    if matched.exists() and calibration.exists():
        cases = [{"model": r["model"], "hinge_loss": number(r["hinge_loss"]), "gain": number(r["gain"])} for r in read_csv(matched)]
        return cases, read_csv(calibration)
    if outcomes_file is None or not Path(outcomes_file).exists():
        return None, None
    losses = {tuple(r[k] for k in KEYS): number(r["hinge_loss"]) for r in read_csv(cases_file or report_dir / "pairwise_pairs.csv")}
    cases = [{"model": r["model"], "hinge_loss": losses[key],
              "gain": number(r["success_steered"]) - number(r["success_unsteered"])}
             for r in read_csv(outcomes_file) if (key := tuple(r[k] for k in KEYS)) in losses]
    assert cases, f"no outcome of {outcomes_file} matches a case"
    return cases, None


def _tool_line(statistics, model, several):
    """The tool's statistics for a model (its own row when there are several, else the pooled one)."""
    if statistics is None:
        return None
    pooled = lambda row: row["pooled"].lower() in ("true", "1")  # noqa: E731
    rows = [r for r in statistics if (r["model"] == model and not pooled(r) if several else pooled(r))]
    return rows[0] if rows else None


def steerability_figure(cases, statistics):
    """Steering gain against hinge loss, one colour per model, with the tool's line, r and p (or a least-squares line)."""
    fig = new_figure(6.5, 4.5)
    ax = add_panel(fig, 0.8, 0.6, 5.5, 3.5)
    models = unique(c["model"] for c in cases)
    for i, model in enumerate(models):
        x = np.array([c["hinge_loss"] for c in cases if c["model"] == model])
        y = np.array([c["gain"] for c in cases if c["model"] == model])
        colour, label, row = f"C{i}", model, _tool_line(statistics, model, len(models) > 1)
        if row is not None:
            slope, intercept = number(row["slope"]), number(row["intercept"])
            caveat = " (!)" if row.get("caveat", "") not in ("", "none") else ""
            label = f"{model}: r = {number(row['pearson_r']):.2f}, p = {number(row['pearson_p']):.2g}, n = {row['n']}{caveat}"
        elif len(x) >= 2 and np.ptp(x) > 0:
            slope, intercept = np.polyfit(x, y, 1)
            label = f"{model}: r = {np.corrcoef(x, y)[0, 1]:.2f}, n = {len(x)}"
        if label != model and np.isfinite(slope) and np.isfinite(intercept):
            xs = np.linspace(x.min(), x.max(), 2)
            ax.plot(xs, slope * xs + intercept, color=colour)
        ax.scatter(x, y, color=colour, s=16, alpha=0.7, label=label)
    ax.set_xlabel("hinge loss (source, target pooled)")
    ax.set_ylabel("steering gain (success steered − unsteered)")
    ax.set_title("hinge loss vs steering gain")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return "steerability.png", fig


def steerability_jobs(report_dir, outcomes_file=None, cases_file=None):
    """steerability.png where there are measured outcomes (load_outcomes), else nothing."""
    cases, statistics = load_outcomes(report_dir, outcomes_file, cases_file)
    return [] if cases is None else [lambda: steerability_figure(cases, statistics)]


def steerability_figures(report_dir, **files):
    """steerability_jobs' figure, if any: a list of (file name, Figure) pairs."""
    return [job() for job in steerability_jobs(report_dir, **files)]


# --- analyze --figures ---------------------------------------------------------------------------

PARTS = (("separability", separability_jobs), ("pairwise", pairwise_jobs), ("steerability", steerability_jobs))
_JOBS = []  # (part, job, figure folder) for the worker processes, which inherit it (fork)


class PartFailed(Exception):
    """A part's figure failed: the part's name and the failure as one line."""


def _one_line(part, error):
    message = " ".join(str(error).split())
    return f"{part}: {type(error).__name__}: {message}" if message else f"{part}: {type(error).__name__}"


def _draw(number):
    part, job, figure_dir = _JOBS[number]
    try:
        save_all([job()], figure_dir)
    except Exception as error:  # noqa: BLE001 - any failure is reported with its part
        raise PartFailed(_one_line(part, error)) from error


def _workers(count):
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return max(1, min(count, cores, 4))


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    report_dir, figure_dir = argv
    for part, jobs in PARTS:  # the files are read here, once; a part that cannot read them fails here
        try:
            _JOBS.extend((part, job, figure_dir) for job in jobs(report_dir))
        except Exception as error:  # noqa: BLE001
            traceback.print_exc()
            print(_one_line(part, error), file=sys.stderr)
            return 1
    try:
        workers = _workers(len(_JOBS))
        if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            # Each figure is drawn and saved on its own: the figures are independent, so the cores draw them side by side.
            with multiprocessing.get_context("fork").Pool(workers) as pool:
                for _ in pool.imap(_draw, range(len(_JOBS))):
                    pass
        else:
            for number in range(len(_JOBS)):
                _draw(number)
    except PartFailed as failure:
        traceback.print_exc()
        print(failure, file=sys.stderr)  # the last line: "PART: ExceptionType: message"
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
