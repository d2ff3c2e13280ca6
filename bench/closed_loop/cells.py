"""The benchmark's unit of work, run in worker processes: the episodes of one cell (model, task, seeds,
perturbation, arm), and the paired observations of the capture.

A job is a plain dict, so that it pickles to a worker and its result depends on nothing but the job:
the same job gives the same successes in any worker, in any order (the seeds fix the episode, the
sampler's noise and the random corruptions). Each worker keeps its own simulators, models, bases and
gains, made on first use: MuJoCo's EGL context is created in the process that renders, never forked.

An arm is None (unsteered) or {"kind": "actadd" | "subspace", "perturbation": p, "source": task, "layer": l,
"gamma": g[, "timesteps": [t, ...] (default: every timestep)]} (the vectors of the job's "bases" file for perturbation p and the source task; the episodes
may run under another perturbation, or clean) or {"kind": "walqr", "perturbation": p, "gains": path} or
{"kind": "gated", ...} (gated.py: ActAdd applied only to samples detected as perturbed).
"""
import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import multiprocessing  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

import envs  # noqa: E402
import gated  # noqa: E402
import policy as policies  # noqa: E402
import train as training  # noqa: E402
import wamsep  # noqa: E402

_cache = {}


def _once(key, make):
    if key not in _cache:
        _cache[key] = make()
    return _cache[key]


def deterministic():
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)


def task(name, pool):
    return _once(("task", name, pool), lambda: envs.Task(name, pool))


def model(weights):
    return _once(("model", str(weights)), lambda: training.load(weights))


def bases(path):
    return _once(("bases", str(path)), lambda: wamsep.read_bases(path, trusted=True))


def controller(arm, job):
    """(controller, layers it needs hooks on: None for all, on_chunk(hooks, k))."""
    kind = arm["kind"]
    if kind in ("actadd", "subspace"):
        make = wamsep.ActAdd if kind == "actadd" else wamsep.SubspaceActAdd
        c = make.from_bases(bases(job["bases"]), perturbation=arm["perturbation"], task=arm["source"],
                            layers=[arm["layer"]], timesteps=arm.get("timesteps"), gamma=arm["gamma"])
        return c, lambda hooks, k: hooks.rollout()
    if kind == "walqr":
        c = wamsep.WALQR(bases(job["bases"]), arm["gains"])

        def next_chunk(hooks, k):
            c.chunk = min(k, c.gains.chunks - 1)
            hooks.rollout()
        return c, next_chunk
    if kind == "gated":
        return gated.controller(arm, bases(job["bases"]))
    raise ValueError(f"arm: unknown kind {kind!r}")


def episodes(job):
    """The successes (bool [len(seeds)]) of one cell."""
    deterministic()
    net, saved = model(job["weights"])
    sim = task(job["task"], job["pool"])
    policy = policies.Policy(net, saved["proprio_mean"], saved["proprio_std"], saved["tasks"].index(job["task"]))
    run = dict(perturbation=job["perturbation"], horizon=job["horizon"], chunk=job.get("execute") or saved["chunk"])
    if job["arm"] is None:
        return envs.rollouts(sim, job["seeds"], policy, **run)
    c, on_chunk = controller(job["arm"], job)
    with wamsep.Steering(net.blocks, c, tokens=net.action_tokens) as hooks:
        policy.steps = lambda: hooks.steps(net.timesteps)
        return envs.rollouts(sim, job["seeds"], policy, on_chunk=lambda k: on_chunk(hooks, k), **run)


def first_observations(job):
    """The first observation of each seed's episode (clean, or under the job's perturbation; for "gripper"
    the perturbed start itself): (images [N, 3, H, W], proprio [N, P])."""
    sim = task(job["task"], job["pool"])
    images, proprios = [], []
    seeds = list(job["seeds"])
    for first in range(0, len(seeds), len(sim.envs)):
        for i, s in enumerate(seeds[first:first + len(sim.envs)]):
            sim.reset(i, s, job["perturbation"])
            image, proprio = envs.observe(sim, i, job["perturbation"], np.random.default_rng([int(s), 99]))
            images.append(image), proprios.append(proprio)
    return np.array(images), np.array(proprios)


def episode_pairs(job):
    """Paired observations along the unsteered episodes of the job's seeds under its perturbation: at every
    policy call, the observation the policy saw and the same state observed clean. Returns (clean images,
    clean proprio, perturbed images, perturbed proprio, the calls' noise seeds)."""
    deterministic()
    net, saved = model(job["weights"])
    sim = task(job["task"], job["pool"])
    policy = policies.Policy(net, saved["proprio_mean"], saved["proprio_std"], saved["tasks"].index(job["task"]))
    seen, clean, noise_seeds = [], [], []

    def observed_policy(images, proprios, seeds):
        noise_seeds.extend(int(s) for s in seeds)
        return policy(images, proprios, seeds)
    envs.rollouts(sim, job["seeds"], observed_policy, perturbation=job["perturbation"], horizon=job["horizon"],
                  chunk=job.get("execute") or saved["chunk"], observations=seen, clean_observations=clean)
    stack = lambda rows, i: np.array([row[i] for row in rows])  # noqa: E731
    return stack(clean, 2), stack(clean, 3), stack(seen, 2), stack(seen, 3), np.array(noise_seeds)


def _call(item):
    function, job = item
    return globals()[function](job)


class Workers:
    """Runs jobs in `count` forked processes (count 1: in this process), results in the jobs' order."""

    def __init__(self, count):
        self.count = count
        self.pool = multiprocessing.get_context("fork").Pool(count) if count > 1 else None

    def map(self, function, jobs):
        items = [(function, job) for job in jobs]
        if self.pool is None:
            return [_call(item) for item in items]
        return self.pool.map(_call, items, chunksize=1)

    def close(self):
        if self.pool is not None:
            self.pool.close()
            self.pool.join()
