"""What the package's tests share: the environment CTest gives them (python/tests/CMakeLists.txt),
the CLI, the skip for a missing python3-torch, and a capture of the small DiT on clean and
perturbed inputs."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

CLI = os.environ["WAM_CLI"]
SOURCE = Path(os.environ["WAM_SOURCE_DIR"])
WORK = Path(os.environ["WAM_TEST_DIR"])
WORK.mkdir(parents=True, exist_ok=True)
SKIP = 77  # SKIP_RETURN_CODE in python/tests/CMakeLists.txt


def require_torch():
    """torch, or exit 77 (CTest: skipped) with one line saying why."""
    try:
        import torch
    except ImportError as error:
        print(f"SKIPPED: python3-torch is missing ({error}); `bash .ci/setup` installs it", flush=True)
        sys.exit(SKIP)
    torch.manual_seed(0)
    return torch


def run_cli(*args, check=True):
    result = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"wam-separability {' '.join(map(str, args))}: exit {result.returncode}\n{result.stderr}")
    return result


def batch_of_tasks(model, tasks, n, seed, perturbation=None):
    """n episodes of each task, one batch: (episode tensors, the task name of each sample)."""
    import torch
    from wamsep.tinydit import episodes

    parts = [episodes(model, k, n, seed=seed, perturbation=perturbation) for k in range(tasks)]
    batch = {key: torch.cat([p[key] for p in parts]) for key in parts[0]}
    return batch, [f"task_{k}" for k in range(tasks) for _ in range(n)]


class Fanout:
    """A sink that appends each sample to several perturbations of one DumpWriter: the clean run is
    the pos side of every perturbation (the same seeds: pairs by index with each perturbed run)."""

    def __init__(self, writer, perturbations):
        self.writer, self.perturbations = writer, perturbations
        self.layers, self.timesteps = writer.layers, writer.timesteps

    def append(self, perturbation, task, side, values, **kwargs):
        return [self.writer.append(p, task, side, values, **kwargs) for p in self.perturbations][0]


PERTURBATIONS = ("noise", "camera", "gripper", "control")


def capture_dit(path, model, *, tasks=3, n=12, perturbations=PERTURBATIONS, rows=True, buffer_bytes=None, seed=1):
    """Captures the DiT's blocks (pooled over the action tokens, rows = the action tokens) into a dump:
    the clean run (episodes' seed `seed`) as pos of every perturbation; each perturbation's run on the
    same seeds as neg; "control" is a second clean run (seed + 1): the same distribution, no
    perturbation. Returns the batches run, by (perturbation or "clean")."""
    import wamsep

    kwargs = {} if buffer_bytes is None else {"buffer_bytes": buffer_bytes}
    batches = {}
    with wamsep.DumpWriter(path, model="tiny-dit", module="action", layers=range(len(model.blocks)),
                           timesteps=model.timesteps, **kwargs) as dump:
        with wamsep.Recorder(model.blocks, Fanout(dump, perturbations), tokens=model.action_tokens, rows=rows) as clean:
            batches["clean"], names = batch_of_tasks(model, tasks, n, seed=seed)
            with clean.sample("pos", names, "clean"):
                model.sample(batches["clean"], steps=clean.steps(model.timesteps))
        with wamsep.Recorder(model.blocks, dump, tokens=model.action_tokens, rows=rows) as recorder:
            for p in perturbations:
                batches[p], names = batch_of_tasks(model, tasks, n, seed=seed + 1 if p == "control" else seed,
                                                   perturbation=None if p == "control" else p)
                with recorder.sample("neg", names, p):
                    model.sample(batches[p], steps=recorder.steps(model.timesteps))
    return batches
