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
import pathlib
import sys
import time

import numpy as np
import torch

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import envs  # noqa: E402
import policy as policies  # noqa: E402

TASKS = ["reach-v3", "button-press-topdown-v3"]
HORIZON, CHUNK = 120, 8


def deterministic():
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)


def collect(tasks, demos, pool):
    data = []
    for index, name in enumerate(tasks):
        task = pool.get(name) or envs.Task(name, 1)
        image, proprio, actions, rate = envs.expert_demos(task, range(100000, 100000 + demos), HORIZON, CHUNK)
        print(f"train: {name}: {demos} expert demos, expert success {rate:.2f}, {len(image)} chunks", flush=True)
        data.append((image, proprio, actions, np.full(len(image), index)))
    return [np.concatenate(parts) for parts in zip(*data)]


def train(architecture, tasks, *, seed=0, demos=30, iterations=1500, batch=128, pool=None, log=lambda text: print(text, flush=True)):
    deterministic()
    started = time.time()
    image, proprio, actions, task = collect(tasks, demos, pool or {})
    collected = time.time() - started
    mean, std = proprio.mean(0), proprio.std(0) + 1e-3
    model = policies.make_model(architecture, len(tasks), seed)
    model.train()
    generator = torch.Generator().manual_seed(seed)
    X = (torch.tensor(image), torch.tensor((proprio - mean) / std, dtype=torch.float32), torch.tensor(actions),
         torch.tensor(task))
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, max_lr=1e-3, total_steps=iterations, pct_start=0.05)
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
    return {"architecture": architecture, "tasks": tasks, "seed": seed, "demos": demos, "iterations": iterations,
            "batch": batch, "proprio_mean": mean, "proprio_std": std, "state_dict": model.state_dict(),
            "seconds_collect": collected, "seconds_total": time.time() - started, "horizon": HORIZON, "chunk": CHUNK}


def load(path):
    saved = torch.load(path)
    model = policies.make_model(saved["architecture"], len(saved["tasks"]), saved["seed"])
    model.load_state_dict(saved["state_dict"])
    model.eval()
    return model, saved


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--architecture", choices=policies.ARCHITECTURES, default="joint")
    parser.add_argument("--tasks", nargs="+", default=TASKS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--demos", type=int, default=30)
    parser.add_argument("--iterations", type=int, default=1500)
    parser.add_argument("-o", "--output", type=pathlib.Path)
    args = parser.parse_args()
    saved = train(args.architecture, args.tasks, seed=args.seed, demos=args.demos, iterations=args.iterations)
    out = args.output or HERE / "weights" / f"{args.architecture}.pt"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial")
    torch.save(saved, tmp)
    tmp.rename(out)
    print(f"train: wrote {out} ({saved['seconds_total']:.0f} s, of which collecting demos {saved['seconds_collect']:.0f} s)")


if __name__ == "__main__":
    main()
