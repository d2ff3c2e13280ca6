"""Behaviour cloning of the benchmark's policies on the scripted experts' demonstrations (CPU).

    .venv/bin/python bench/closed_loop/train.py --architecture joint [--tasks reach-v3 ...] [--seed 0]

writes bench/closed_loop/weights/<architecture>.pt (the state dict, the proprio normalisation, the task
list, the training settings and the time it took). Demonstration seeds are 100000 + i, disjoint from
the evaluation seeds run.py uses. Deterministic for a given seed and thread count (torch.manual_seed,
torch.use_deterministic_algorithms(True), one intra-op thread).
"""
import os

# Bit-identical reruns need one thread in every numeric library, set before numpy and torch load:
# with OMP's default thread count the dump's activations differed in the last bits between two runs
# (max 5e-6) though torch.set_num_threads(1) was called; with OMP_NUM_THREADS=1 they are identical.
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import hashlib
import pathlib
import sys
import time

import numpy as np
import torch

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import envs  # noqa: E402
import policy as policies  # noqa: E402

# Six of MetaWorld's MT10 tasks (its scripted experts succeed on all of them; the other four need grasping).
TASKS = ["reach-v3", "button-press-topdown-v3", "drawer-close-v3", "door-open-v3", "window-open-v3", "window-close-v3"]
HORIZON, CHUNK = 150, 8
EVERY, ACTION_NOISE = 2, 0.3  # a training sample every 2 steps; DART noise on the executed expert actions
DEMOS, ITERATIONS, BATCH = 40, 10000, 64
# reach-v3 needs its goal within 5 cm from the proprio's goal xyz alone: at 40 demos both models reached
# 0.79-0.84 clean (100 probe episodes), below the 0.90 the benchmark asks, so it gets 4x the demos.
DEMO_FACTOR = {"reach-v3": 4}


def demos_of(name, demos):
    return demos * DEMO_FACTOR.get(name, 1)
LEARNING_RATE = 2e-3  # AdamW under a one-cycle schedule peaking here


def deterministic():
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)


def collect(tasks, demos, pool):
    data = []
    for index, name in enumerate(tasks):
        task = pool.get(name) or envs.Task(name, 1)
        count = demos_of(name, demos)
        image, proprio, actions, rate = envs.expert_demos(task, range(100000, 100000 + count), HORIZON, CHUNK,
                                                          every=EVERY, action_noise=ACTION_NOISE)
        print(f"train: {name}: {count} expert demos, expert success {rate:.2f}, {len(image)} chunks", flush=True)
        data.append((image, proprio, actions, np.full(len(image), index)))
    return [np.concatenate(parts) for parts in zip(*data)]


def train(architecture, tasks, *, seed=0, demos=DEMOS, iterations=ITERATIONS, batch=BATCH, pool=None, data=None,
          log=lambda text: print(text, flush=True)):
    """data: collect(tasks, demos, pool)'s arrays, when several architectures are trained on the same demos."""
    deterministic()
    started = time.time()
    image, proprio, actions, task = data if data is not None else collect(tasks, demos, pool or {})
    proprio = policies.features(proprio)
    collected = time.time() - started
    mean, std = proprio.mean(0), proprio.std(0) + 1e-3
    model = policies.make_model(architecture, len(tasks), seed)
    model.train()
    generator = torch.Generator().manual_seed(seed)
    X = (torch.tensor(image), torch.tensor((proprio - mean) / std, dtype=torch.float32), torch.tensor(actions),
         torch.tensor(task))
    optimiser = torch.optim.AdamW(model.parameters(), lr=LEARNING_RATE, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, max_lr=LEARNING_RATE, total_steps=iterations, pct_start=0.05)
    for step in range(iterations):
        idx = torch.randint(0, len(X[0]), (batch,), generator=generator)
        loss = policies.denoising_loss(model, X[0][idx], X[1][idx], X[2][idx], X[3][idx], generator)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        schedule.step()
        if step % 500 == 0 or step == iterations - 1:
            log(f"train: {architecture} step {step} loss {loss.item():.4f} ({time.time() - started:.0f} s)")
    model.eval()
    return {"architecture": architecture, "tasks": tasks, "seed": seed, "demos": demos, "demo_factor": dict(DEMO_FACTOR), "iterations": iterations,
            "batch": batch, "learning_rate": LEARNING_RATE, "proprio_mean": mean, "proprio_std": std, "state_dict": model.state_dict(),
            "seconds_collect": collected, "seconds_total": time.time() - started, "horizon": HORIZON, "chunk": CHUNK,
            "every": EVERY, "action_noise": ACTION_NOISE}


def load(path):
    saved = torch.load(path)
    model = policies.make_model(saved["architecture"], len(saved["tasks"]), saved["seed"])
    model.load_state_dict(saved["state_dict"])
    model.eval()
    return model, saved


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--architecture", nargs="+", choices=policies.ARCHITECTURES, default=["joint"])
    parser.add_argument("--tasks", nargs="+", default=TASKS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--demos", type=int, default=DEMOS)
    parser.add_argument("--iterations", type=int, default=ITERATIONS)
    parser.add_argument("-o", "--output", type=pathlib.Path, help="the folder for <architecture>.pt (default: weights/)")
    args = parser.parse_args()
    deterministic()
    started = time.time()
    data = cached_demos(args.tasks, args.demos)
    collect_seconds = time.time() - started
    log = f"collecting demos {collect_seconds:.0f} s"
    for architecture in args.architecture:
        saved = train(architecture, args.tasks, seed=args.seed, demos=args.demos, iterations=args.iterations, data=data)
        saved["seconds_collect"] = collect_seconds
        out = (args.output or HERE / "weights") / f"{architecture}.pt"
        save(saved, out)
        print(f"train: wrote {out} (training {saved['seconds_total']:.0f} s; {log})", flush=True)


def cached_demos(tasks, demos):
    """collect()'s arrays, kept in build/closed_loop-demos/ per setting so that a second architecture (or a
    regeneration check) trains on the same demos without rendering them again."""
    key = f"{'+'.join(f'{t}x{demos_of(t, demos)}' for t in tasks)}-{HORIZON}-{CHUNK}-{EVERY}-{ACTION_NOISE}"
    path = HERE.parent.parent / "build" / "closed_loop-demos" / f"{hashlib.sha1(key.encode()).hexdigest()[:16]}.npz"
    if path.exists():
        with np.load(path) as f:
            return [f[name] for name in ("image", "proprio", "actions", "task")]
    data = collect(tasks, demos, {})
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.partial.npz")
    np.savez(tmp, **dict(zip(("image", "proprio", "actions", "task"), data)))
    tmp.rename(path)
    return data


def save(saved, out):
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial")
    torch.save(saved, tmp)
    tmp.rename(out)


if __name__ == "__main__":
    main()
