"""Reruns a sample of a --cache run's cells from scratch and compares them with the kept ones, episode by
episode: the check that run.py's figures reproduce exactly (fixed seeds, one thread, deterministic kernels).

    .venv/bin/python bench/closed_loop/recheck.py [DIR] [--sample 12] [--seed 0] [--workers 2]

DIR is run.py's -o folder (default build/closed_loop); its cells/ holds one <key>.npy (the successes) and
<key>.json (the job) per cell. The jobs name the weights, bases, gains and dump files of that run, which
must still be there. Exit 0 when every sampled cell is identical, 1 otherwise."""
import argparse
import json
import pathlib
import random
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402

import cells  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dir", type=pathlib.Path, nargs="?", default=HERE.parent.parent / "build" / "closed_loop")
    parser.add_argument("--sample", type=int, default=12, help="cells to rerun (drawn with --seed)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    kept = sorted((args.dir / "cells").glob("*.json"))
    if not kept:
        sys.exit(f"recheck: no cells with their jobs under {args.dir / 'cells'} (run run.py with --cache)")
    chosen = random.Random(args.seed).sample(kept, min(args.sample, len(kept)))
    jobs = [json.loads(path.read_text()) for path in chosen]
    workers = cells.Workers(args.workers)
    rerun = workers.map("episodes", jobs)
    workers.close()
    differ = 0
    for path, job, again in zip(chosen, jobs, rerun):
        before = np.load(path.with_suffix(".npy"))
        same = before.shape == again.shape and bool((before == again).all())
        differ += not same
        arm = (job["arm"] or {}).get("kind", "unsteered")
        print(f"recheck: {pathlib.Path(job['weights']).stem} {job['task']} {job['perturbation'] or 'clean'} {arm}: "
              f"{int(before.sum())}/{len(before)} kept, {int(again.sum())}/{len(again)} rerun: "
              + ("identical" if same else "DIFFERENT"))
    print(f"recheck: {len(chosen) - differ} of {len(chosen)} cells identical episode by episode")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
