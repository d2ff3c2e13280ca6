"""Open-loop reach of ActAdd on the closed-loop benchmark's two trained policies (issue 29, item 5), without
the environment: recorded clean observations (the behaviour-cloning demos' chunk starts, the arrays
bench/closed_loop/train.py caches under build/closed_loop-demos/) with the perturbations that need no
re-rendering applied to them as envs.observe does (proprio, lighting, noise, occlusion, dropout; camera and
gripper need the simulator and are left out). Per (model, task, perturbation): the mean contrast of the
pooled action tokens measured on 32 calibration pairs, ActAdd at blocks 1 and 2 (the benchmark's layer grid)
and at every block with sequentially measured vectors, gamma = 1, each replayed with wamsep.action_reach on
64 held-out pairs (the same sampler noise), and the gated ActAdd at block 1 (fpr 0.05 on the calibration
pairs' clean samples; the last column: the share of held-out unsteered (sample, step) decisions it gates on,
perturbed and clean). Prints one table row per (model, task, perturbation).

    PYTHONPATH=build/python .venv/bin/python bench/open_loop_reach.py [--demos PATH] [--tasks ...]

The demos are training inputs of both policies: in distribution, and easier than fresh episodes.
"""
import argparse
import hashlib
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "closed_loop"))

import numpy as np  # noqa: E402
import torch  # noqa: E402

import envs  # noqa: E402
import policy as policies  # noqa: E402
import train as training  # noqa: E402
import wamsep  # noqa: E402

PERTURBATIONS = ("proprio", "lighting", "noise", "occlusion", "dropout")
CALIBRATION, HELD_OUT = 32, 64


def perturb(images, proprio, name, seeds):
    """envs.observe's corruption of recorded observations (one rng per observation, from its seed)."""
    images, proprio = images.copy(), proprio.copy()
    for i, s in enumerate(seeds):
        rng = np.random.default_rng([int(s), 99])
        if name == "proprio":
            proprio[i, 0:3] += np.array(envs.STRENGTH["proprio"], dtype=np.float32)
        elif name == "lighting":
            images[i] = images[i] * np.array(envs.STRENGTH["lighting"], dtype=np.float32)[:, None, None]
        elif name == "noise":
            images[i] = images[i] + envs.STRENGTH["noise"] * rng.normal(size=images[i].shape).astype(np.float32)
        elif name == "occlusion":
            side = envs.STRENGTH["occlusion"]
            y, x = rng.integers(0, envs.IMAGE - side, size=2)
            images[i, :, y:y + side, x:x + side] = 0.5
        elif name == "dropout" and rng.random() < envs.STRENGTH["dropout"]:
            images[i] = 0.0
    return images, proprio


def contrast(net, clean, perturbed, layer):
    means = {}
    for name, batch in (("clean", clean), ("perturbed", perturbed)):
        sink = wamsep.MemorySink()
        with wamsep.Recorder(net.blocks, sink, timesteps=net.timesteps, tokens=net.action_tokens) as recorder:
            with recorder.sample("pos", "t", "p"):
                net.sample(batch, steps=recorder.steps(net.timesteps))
        means[name] = sink.arrays("p", "t", "pos").astype(np.float64)
    return means, {(layer, t): (means["clean"] - means["perturbed"]).mean(0)[layer, s] for s, t in enumerate(net.timesteps)}


def main():
    tasks_default = training.TASKS
    key = f"{'+'.join(tasks_default)}-{training.DEMOS}-{training.HORIZON}-{training.CHUNK}-{training.EVERY}-{training.ACTION_NOISE}"
    demos_default = HERE.parent / "build" / "closed_loop-demos" / f"{hashlib.sha1(key.encode()).hexdigest()[:16]}.npz"
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=pathlib.Path, default=demos_default)
    parser.add_argument("--weights", type=pathlib.Path, default=HERE / "closed_loop" / "weights")
    parser.add_argument("--models", nargs="+", default=list(policies.ARCHITECTURES))
    parser.add_argument("--tasks", nargs="+", default=tasks_default)
    parser.add_argument("--perturbations", nargs="+", default=list(PERTURBATIONS))
    args = parser.parse_args()
    if not args.demos.exists():
        raise SystemExit(f"open_loop_reach: {args.demos}: no recorded demos (bench/closed_loop/train.py writes them)")
    torch.set_num_threads(1)
    started = time.time()
    data = np.load(args.demos)
    print("| model | task | perturbation | block 1: reach | clean change | block 2: reach | clean change | "
          "all blocks (sequential): reach | clean change | gated block 1: reach | clean change | gate on: perturbed / clean |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for architecture in args.models:
        net, saved = training.load(args.weights / f"{architecture}.pt")
        for task in args.tasks:
            index = saved["tasks"].index(task)
            rows = np.flatnonzero(data["task"] == index)
            rows = rows[np.linspace(0, len(rows) - 1, CALIBRATION + HELD_OUT).round().astype(int)]
            pol = policies.Policy(net, saved["proprio_mean"], saved["proprio_std"], index)
            seeds = np.arange(len(rows)) + 500000
            images, proprio = data["image"][rows], data["proprio"][rows]
            for p in args.perturbations:
                pimages, pproprio = perturb(images, proprio, p, seeds)
                clean = pol.episode(images, proprio, seeds)
                pert = pol.episode(pimages, pproprio, seeds)
                cal = [{k: v[:CALIBRATION] for k, v in e.items()} for e in (clean, pert)]
                test = [{k: v[CALIBRATION:] for k, v in e.items()} for e in (clean, pert)]
                cells = []
                for layer in (1, 2):
                    means, vectors = contrast(net, *cal, layer)
                    cells.append(wamsep.action_reach(net, *test, wamsep.Steering(net.blocks, wamsep.ActAdd(vectors),
                                                                                 tokens=net.action_tokens)))
                    if layer == 1:
                        gate_means, gate_vectors = means, vectors
                sequential = wamsep.sequential_vectors(net, *cal, layers=range(len(net.blocks)))
                cells.append(wamsep.action_reach(net, *test, wamsep.Steering(net.blocks, wamsep.ActAdd(sequential),
                                                                             tokens=net.action_tokens)))
                clean_samples = {(1, t): gate_means["clean"][:, 1, s] for s, t in enumerate(net.timesteps)}
                perturbed_samples = {(1, t): gate_means["perturbed"][:, 1, s] for s, t in enumerate(net.timesteps)}
                gated = wamsep.Gated.from_samples(wamsep.ActAdd(gate_vectors), clean_samples, perturbed_samples, fpr=0.05)
                cells.append(wamsep.action_reach(net, *test, wamsep.Steering(net.blocks, gated, tokens=net.action_tokens)))
                held_out, _ = contrast(net, *test, 1)  # unsteered: the gate's decisions at block 1, every step
                on = {side: np.mean([gated.gates.get(1, t).coordinates(held_out[side][:, 1, s]) > gated.gates.get(1, t).threshold
                                     for s, t in enumerate(net.timesteps)]) for side in ("clean", "perturbed")}
                print(f"| {architecture} | {task} | {p} | " + " | ".join(
                    f"{r.reach:+.2f} [{r.reach_interval[0]:+.2f}, {r.reach_interval[1]:+.2f}] | {r.clean_change:.2f}"
                    for r in cells) + f" | {on['perturbed']:.2f} / {on['clean']:.2f} |", flush=True)
    print(f"\n{time.time() - started:.0f} s; {CALIBRATION} calibration and {HELD_OUT} held-out pairs per row, demos "
          f"{args.demos.name}")


if __name__ == "__main__":
    main()
