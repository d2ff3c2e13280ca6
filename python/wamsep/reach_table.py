"""The open-loop reach of proposed steers as a CSV that `predict --reach` and `analyze --reach` read, so
that the verdicts use what the model says where the model is at hand (docs/method.md, "Reach").

    rows = [wamsep.ReachRow("my-model", "camera", "task_0", "task_0", layer=2, timesteps=[999, 500],
                            gamma=1.0, reach=wamsep.action_reach(model, clean, perturbed, steering))]
    wamsep.write_reach_table("reach.csv", rows)
    # wam-separability predict DUMP --reach reach.csv -o out/pred

One row per (model, perturbation, source_task, task): the steer with source_task's vector applied to task's
inputs (source_task == task: the task's own vector), at `layer` and `timesteps`, strength `gamma`.
"""
import csv
import dataclasses
import math
import os
import pathlib
from typing import Iterable, Optional, Sequence, Union

from . import _formats
from .reach import ActionReach

# The columns, in order: io/reach_format.hpp's names (through _formats.py), which predict's reader requires.
_names = _formats.reach
COLUMNS = (_names.model, _names.perturbation, _names.source_task, _names.task, _names.layer, _names.timesteps, _names.gamma,
           _names.pairs, _names.reach, _names.reach_low, _names.reach_high, _names.clean_change, _names.clean_change_low,
           _names.clean_change_high, _names.action_error)


@dataclasses.dataclass(frozen=True)
class ReachRow:
    """One measured steer: which vector on which task's inputs, where, how strongly, and its ActionReach."""

    model: str
    perturbation: str
    source_task: str
    task: str
    layer: int
    timesteps: Optional[Sequence[float]]
    gamma: float
    reach: ActionReach


def write_reach_table(path: Union[str, os.PathLike], rows: Iterable[ReachRow]) -> None:
    """Writes the rows to `path` (CSV, written to a temporary name and renamed). timesteps None: "all".
    action_error: the mean action error per pair; where it is 0 (ActionReach.no_action_error) the six
    ratio columns are left empty."""
    path = pathlib.Path(path)
    lines = []
    for row in rows:
        r = row.reach
        values = [r.reach, *r.reach_interval, r.clean_change, *r.clean_change_interval]
        if r.no_action_error:
            cells = [""] * len(values)
        elif all(math.isfinite(v) for v in values):
            cells = [repr(float(v)) for v in values]
        else:
            raise ValueError(f"reach of {row.model} / {row.perturbation} / {row.source_task} -> {row.task}: a value is not "
                             f"finite ({values}): too few pairs for the bootstrap")
        times = "all" if row.timesteps is None else ";".join(f"{float(t):g}" for t in row.timesteps)
        lines.append([row.model, row.perturbation, row.source_task, row.task, int(row.layer), times, repr(float(row.gamma)),
                      r.pairs, *cells, repr(0.0 if r.no_action_error else float(r.error.mean()))])
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        writer.writerows(lines)
    tmp.replace(path)
