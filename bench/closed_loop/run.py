"""The closed-loop benchmark in one command: trained DiT diffusion policies on MetaWorld tasks, their success
under perturbations, unsteered and steered, and the tool's predictions checked against those outcomes.

    .venv/bin/python bench/closed_loop/run.py [--smoke] [--cli build/cli/wam-separability] [-o DIR] [--workers 2]

Stages per model (each timed): train (only if bench/closed_loop/weights/<model>.pt is missing: train.py),
evaluate (clean and perturbed success, unsteered), capture (a dump of paired clean / perturbed first
observations with wamsep.Recorder), analyze (the tool's verdicts and groups), basis (the steering
vectors), dynamics (latent Jacobians on nominal inputs, wamsep.write_dynamics), lqr (WA-LQR gains, one
file per lqr setting tried), select (each arm's free parameters on validation seeds only), steer (test
seeds: each arm on perturbed and on clean inputs), outcomes (the --outcomes CSV: own-task and source ->
target rows), calibrate (analyze DUMP --outcomes). Writes DIR (default build/closed_loop) and, unless
--smoke or --no-doc, docs/closed-loop.md.

Reproducibility: seeds are fixed (demos 100000+, capture 200000+, nominal 250000+, validation 300000+,
test 400000+; the sampler's initial noise per call from the episode seed and chunk index; random
corruptions from the episode seed), OMP / OpenBLAS / MKL and torch run one thread with
torch.use_deterministic_algorithms(True), MuJoCo is deterministic on one machine, and every cell's
episodes are a function of the cell alone (cells.py), whichever worker runs them.
"""
import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import csv
import hashlib
import json
import math
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402
import torch  # noqa: E402

import cells  # noqa: E402
import envs  # noqa: E402
import policy as policies  # noqa: E402
import train as training  # noqa: E402
import wamsep  # noqa: E402

CAPTURE, NOMINAL, REACH, VALIDATION, TEST = 200000, 250000, 260000, 300000, 400000
STEERED_ARMS = ("actadd", "subspace", "walqr")
ARM_SEEDS = "unsteered (arm seeds)"
ARM_NAMES = {"actadd": "ActAdd (own)", "subspace": "SubspaceActAdd", "walqr": "WA-LQR", "source": "ActAdd (source's)",
             "gated": "ActAdd (gated)", "advised": "ActAdd (as advised)"}


def wilson(k, n, z=1.96):
    if n == 0:
        return (float("nan"),) * 3
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return p, max(0.0, centre - half), min(1.0, centre + half)


class Bench:
    def __init__(self, args):
        self.args = args
        self.out = args.output
        self.out.mkdir(parents=True, exist_ok=True)
        self.times = {}
        self.log_lines = []
        self.workers = cells.Workers(args.workers)

    def log(self, text):
        print(text, flush=True)
        self.log_lines.append(text)

    def stage(self, name):
        bench = self

        class Timer:
            def __enter__(self):
                self.start = time.time()

            def __exit__(self, *exc):
                bench.times[name] = bench.times.get(name, 0.0) + time.time() - self.start
                if exc[0] is None:
                    bench.log(f"run: stage {name}: {bench.times[name]:.1f} s")

        return Timer()

    def cli(self, *args, check=True):
        command = [str(self.args.cli), *map(str, args)]
        result = subprocess.run(command, capture_output=True, text=True)
        if check and result.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} exited {result.returncode}: {result.stderr.strip()}")
        return result

    # --- policies -------------------------------------------------------------------------------
    def weights(self, architecture):
        path = self.args.weights / f"{architecture}.pt"
        if not path.exists():
            with self.stage("train"):
                subprocess.run([sys.executable, str(HERE / "train.py"), "--architecture", architecture,
                                "--tasks", *self.args.tasks, "-o", str(self.args.weights)], check=True)
        net, saved = training.load(path)
        if not set(self.args.tasks) <= set(saved["tasks"]):
            raise SystemExit(f"run: {path} was trained on {saved['tasks']}, not on {self.args.tasks}")
        return path, net, saved

    # --- jobs -----------------------------------------------------------------------------------
    def job(self, task, seeds, perturbation, arm=None):
        return {"weights": str(self.path), "task": task, "seeds": [int(s) for s in seeds], "perturbation": perturbation,
                "arm": arm, "bases": str(self.basis_path), "horizon": self.args.horizon or self.saved["horizon"],
                "pool": self.args.pool}

    def episodes(self, jobs):
        """The jobs' successes; with --cache, each job's result is kept under DIR/cells/ by the hash of the job
        and the weights' bytes (a job's result is a function of both), so that a long run can be resumed."""
        if not self.args.cache:
            return self.workers.map("episodes", jobs)
        folder = self.out / "cells"
        folder.mkdir(exist_ok=True)
        # the bases and gains of steered jobs are functions of the weights and these settings
        made_from = (f"{self.weights_digest} capture={self.args.capture} k={self.args.k} nominal={self.args.nominal} "
                     f"strengths={json.dumps(envs.STRENGTH, sort_keys=True)}")
        paths = [folder / f"{job_key(job, made_from)}.npy" for job in jobs]
        todo = [i for i, path in enumerate(paths) if not path.exists()]
        for i, result in zip(todo, self.workers.map("episodes", [jobs[i] for i in todo])):
            tmp = paths[i].with_name(f".{paths[i].stem}.partial.npy")
            np.save(tmp, result)
            paths[i].with_suffix(".json").write_text(json.dumps(jobs[i]))  # for recheck.py
            tmp.rename(paths[i])
        return [np.load(path) for path in paths]

    # --- capture and dynamics -------------------------------------------------------------------
    def policy(self, task_name):
        return policies.Policy(self.net, self.saved["proprio_mean"], self.saved["proprio_std"],
                               self.saved["tasks"].index(task_name))

    def capture(self, name, path):
        """Paired inputs: for each capture seed, the clean and the perturbed observation of the episode's
        first state (for "gripper" the perturbed start itself), the same sampler noise for both."""
        args, net = self.args, self.net
        seeds = np.arange(CAPTURE, CAPTURE + args.capture)
        keys = [(t, p, side) for t in args.tasks for p in args.perturbations for side in ("pos", "neg")]
        observed = self.workers.map("first_observations", [self.job(t, seeds, None if side == "pos" else p)
                                                           for t, p, side in keys])
        with wamsep.DumpWriter(path, model=name, module="blocks (action tokens)", layers=range(len(net.blocks)),
                               timesteps=net.timesteps) as dump, \
                wamsep.Recorder(net.blocks, dump, tokens=net.action_tokens) as recorder:
            for (task_name, perturbation, side), (images, proprios) in zip(keys, observed):
                policy = self.policy(task_name)
                policy.steps = lambda: recorder.steps(net.timesteps)
                with recorder.sample(side, task_name, perturbation):
                    policy(images, proprios, seeds * 1000)

    def dynamics(self, name):
        """Per (task, perturbation): the latent Jacobians of the blocks in that basis, averaged over clean
        nominal first observations the basis did not see, and the dynamics file (paper Sec. 4.2)."""
        args, net = self.args, self.net
        layers = list(range(len(net.blocks)))
        seeds = np.arange(NOMINAL, NOMINAL + args.nominal)
        observed = self.workers.map("first_observations", [self.job(t, seeds, None) for t in args.tasks])
        paths = {}
        for task_name, (images, proprios) in zip(args.tasks, observed):
            episode = self.policy(task_name).episode(images, proprios, seeds * 1000)
            trajectory = [(net.stage_map(c, layers), hidden) for c, hidden in net.trajectory(episode)]
            for perturbation in args.perturbations:
                k = self.bases.get(perturbation=perturbation, task=task_name, layer=0, timestep=net.timesteps[0]).V.shape[1]
                A = np.zeros((len(net.timesteps), len(layers) - 1, k, k))
                z = np.zeros((len(net.timesteps), len(layers), k))
                for step, (stage_map, states) in enumerate(trajectory):
                    V = [self.bases.get(perturbation=perturbation, task=task_name, layer=l, timestep=net.timesteps[step])
                         .V.astype(np.float64) for l in layers]
                    a, zz = wamsep.latent_jacobians(stage_map, states, V, net.action_tokens)
                    A[step], z[step] = a.mean(0), zz.mean(0)
                path = self.out / f"{name}-dynamics-{task_name}-{perturbation}.h5"
                wamsep.write_dynamics(path, layers=layers, timesteps=net.timesteps, A=A, z_nominal=z, model=name,
                                      perturbation=perturbation, task=task_name, source="jvp", inputs=len(seeds))
                paths[task_name, perturbation] = path
        return paths

    def lqr(self, name, dynamics):
        """Gains per (task, perturbation, lqr setting of --lqr-grid)."""
        chunks = math.ceil((self.args.horizon or self.saved["horizon"]) / self.saved["chunk"])
        gains = {}
        for (task_name, perturbation), path in dynamics.items():
            for index, (q, tau_r) in enumerate(self.args.lqr_grid):
                out = self.out / f"{name}-gains-{task_name}-{perturbation}-{index}.h5"
                self.cli("lqr", self.basis_path, path, "--setpoint", "nominal", "--lambda", "0", "--q", q,
                         "--tau-r", tau_r, "--chunks", chunks, "-o", out, "--trusted")
                gains[task_name, perturbation, index] = str(out)
        return gains

    # --- arms -----------------------------------------------------------------------------------
    def candidates(self, task_name, perturbation, gains):
        """Every arm's settings tried on validation seeds, in order (the first of equal rates wins)."""
        args = self.args
        tried = {"actadd": [], "subspace": [], "walqr": []}
        for kind in ("actadd", "subspace"):
            tried[kind] = [{"kind": kind, "perturbation": perturbation, "source": task_name, "layer": layer, "gamma": gamma}
                           for layer in args.layers for gamma in args.gammas]
        tried["walqr"] = [{"kind": "walqr", "perturbation": perturbation, "gains": gains[task_name, perturbation, index],
                           "q": q, "tau_r": tau_r}
                          for index, (q, tau_r) in enumerate(args.lqr_grid)]
        return tried

    def select(self, gains):
        args = self.args
        val = np.arange(VALIDATION, VALIDATION + args.validation)
        tried = {(t, p): self.candidates(t, p, gains) for t in args.tasks for p in args.perturbations}
        flat = [((t, p), kind, arm) for (t, p), by_kind in tried.items() for kind, arms in by_kind.items() for arm in arms]
        rates = self.episodes([self.job(t, val, p, arm) for (t, p), _, arm in flat])
        chosen = {}
        for (key, kind, arm), success in zip(flat, rates):
            best = chosen.get((key, kind))
            if best is None or success.mean() > best[0]:
                chosen[key, kind] = (success.mean(), arm)
        return {key: arm for key, (_, arm) in chosen.items()}, {key: rate for key, (rate, _) in chosen.items()}

    @staticmethod
    def sources(groups, perturbation, target, tasks):
        """Every other member of the target's predicted group, and the first task outside it (a cross-group pair)."""
        group_of = {row["task"]: row["group"] for row in groups if row["perturbation"] == perturbation}
        inside = [t for t in tasks if t != target and target in group_of and group_of.get(t) == group_of[target]]
        outside = [t for t in tasks if t != target and t not in inside]
        return inside + outside[:1]

    # --- the chain ------------------------------------------------------------------------------
    def run(self):
        args = self.args
        cells.deterministic()
        results = {"cells": [], "outcomes": [], "models": {}, "horizon": args.horizon}
        test = np.arange(TEST, TEST + args.episodes)
        for architecture in args.models:
            self.path, self.net, self.saved = self.weights(architecture)
            self.weights_digest = hashlib.sha256(self.path.read_bytes()).hexdigest()
            results["horizon"] = args.horizon or self.saved["horizon"]
            name = f"{architecture}-dit"
            self.basis_path = self.out / f"{name}-basis.h5"
            info = {"seconds_train": self.saved["seconds_total"], "seconds_collect": self.saved.get("seconds_collect"),
                    "iterations": self.saved["iterations"], "demos": self.saved["demos"],
                    "demo_factor": self.saved.get("demo_factor", {})}
            results["models"][name] = info
            conditions = [None, *args.perturbations]
            with self.stage("evaluate"):
                keys = [(t, p) for t in args.tasks for p in conditions]
                unsteered = dict(zip(keys, self.episodes([self.job(t, test, p) for t, p in keys])))
                for (t, p), s in unsteered.items():
                    self.cell(results, name, t, p, "unsteered", s)
            info["arms"] = architecture in (args.arms_for or args.models)
            if not info["arms"]:
                continue
            dump = self.out / f"{name}.h5"
            with self.stage("capture"):
                if dump.exists():
                    dump.unlink()
                self.capture(name, dump)
            with self.stage("analyze"):
                self.cli("inspect", dump)
                report = self.out / f"{name}-analyze"
                self.cli("analyze", dump, "-o", report)
                info["verdicts"] = read_csv(report / "predict_verdicts.csv")
                groups = read_csv(report / "groups.csv")
            with self.stage("basis"):
                self.cli("basis", dump, "-k", args.k, "-o", self.basis_path)
                self.bases = wamsep.read_bases(self.basis_path)
            with self.stage("reach"):
                reach = self.out / f"{name}-reach.csv"
                self.reach(name, info["verdicts"], groups, reach)
                info["reach"] = read_csv(reach)
            with self.stage("dynamics"):
                dynamics = self.dynamics(name)
            with self.stage("lqr"):
                gains = self.lqr(name, dynamics)
            with self.stage("select"):
                chosen, validation = self.select(gains)
            info["chosen"] = {f"{t}|{p}|{kind}": {**{k: v for k, v in arm.items() if k not in ("gains", "perturbation")},
                                                  "validation_success": validation[(t, p), kind]}
                              for ((t, p), kind), arm in chosen.items()}
            with self.stage("steer"):
                self.steer(results, name, test[:args.arm_episodes or args.episodes], chosen, unsteered, groups,
                           {(v["perturbation"], v["task"]): v for v in info["verdicts"]})
            with self.stage("outcomes"):
                outcomes = self.out / f"{name}-outcomes.csv"
                write_outcomes(outcomes, [o for o in results["outcomes"] if o["model"] == name])
            with self.stage("calibrate"):
                self.calibrate(info, dump, outcomes, name, reach)
        results["times"] = self.times
        self.workers.close()
        (self.out / "results.json").write_text(json.dumps(results, indent=1, default=float))
        return results

    @staticmethod
    def advised(verdict, perturbation, task):
        """The steer the tool's advice prints, as printed: ActAdd with the task's own vector at the verdict's
        layer and its timesteps there, gamma 1 (every timestep where no cell passes)."""
        times = verdict["actadd_timesteps"]
        return {"kind": "actadd", "perturbation": perturbation, "source": task, "layer": int(verdict["actadd_layer"]),
                "gamma": 1.0, "timesteps": None if times == "none" else [float(x) for x in times.split(";")]}

    def steer(self, results, name, test, chosen, unsteered, groups, verdicts):
        args = self.args
        plan = []  # (target, perturbation, arm name, arm, condition)
        for t in args.tasks:
            for p in args.perturbations:
                for kind in STEERED_ARMS:
                    arm = chosen[(t, p), kind]
                    plan += [(t, p, kind, arm, p), (t, p, kind, arm, None)]
                own = chosen[(t, p), "actadd"]
                gate = {**own, "kind": "gated", "dump": str(self.out / f"{name}.h5"), "fpr": args.gate_fpr}
                plan += [(t, p, "gated", gate, p), (t, p, "gated", gate, None)]
                advised = self.advised(verdicts[p, t], p, t)
                plan += [(t, p, "advised", advised, p), (t, p, "advised", advised, None)]
                for s in self.sources(groups, p, t, args.tasks):
                    plan.append((t, p, "source", {**own, "source": s}, p))
        outcomes = self.episodes([self.job(t, test, condition, arm) for t, p, _, arm, condition in plan])
        if len(test) < args.episodes:  # the unsteered rate on the seeds the arms ran on, beside the full one
            for t in args.tasks:
                for p in [None, *args.perturbations]:
                    self.cell(results, name, t, p, ARM_SEEDS, unsteered[t, p][:len(test)])
        for (t, p, kind, arm, condition), s in zip(plan, outcomes):
            extra = {k: v for k, v in arm.items() if k not in ("kind", "gains", "perturbation", "dump")}
            self.cell(results, name, t, condition, ARM_NAMES[kind], s, steered_for=p, **extra)
            if condition is not None and kind in ("actadd", "source"):
                results["outcomes"].append({
                    "model": name, "perturbation": p, "source_task": arm["source"], "target_task": t,
                    # the unsteered rate on the same seeds (the first len(s) test seeds): a paired gain
                    "success_unsteered": unsteered[t, p][:len(s)].mean(), "success_steered": s.mean(), "n_trials": len(s)})

    def calibrate(self, info, dump, outcomes, name, reach):
        """analyze --outcomes on the activations alone, and (where the CLI has --reach) with the reach file too."""
        runs = [("", [])]
        if "--reach" in self.cli("analyze", "--help").stdout:
            runs.append(("_reach", ["--reach", reach]))
        for suffix, extra in runs:
            calibrated = self.out / f"{name}-calibrated{suffix.replace('_', '-')}"
            result = self.cli("analyze", dump, "--outcomes", outcomes, *extra, "-o", calibrated, check=False)
            if result.returncode == 0:
                info["calibration" + suffix] = read_csv(calibrated / "predict_calibration.csv")
                info["outcome_rows" + suffix] = read_csv(calibrated / "predict_outcomes.csv")
                info["predictors" + suffix] = read_csv(calibrated / "predict_predictors.csv")
                info["verdicts" + suffix] = read_csv(calibrated / "predict_verdicts.csv")
            elif "are all equal" in result.stderr:  # e.g. every gain 0 (the smoke test's few episodes)
                info["calibration" + suffix], info["calibration_error" + suffix] = [], result.stderr.strip()
                self.log(f"run: {name}: no calibration: {result.stderr.strip()}")
            else:
                raise RuntimeError(f"analyze --outcomes exited {result.returncode}: {result.stderr.strip()}")

    def reach(self, name, verdicts, groups, path):
        """Open-loop reach (wamsep.action_reach, no environment) of the steer the tool advises: ActAdd at the
        verdict's layer and timesteps, gamma 1, with the task's own vector and with each source's the bench tries.
        The pairs: along unsteered episodes under the perturbation (held-out seeds REACH+), at every policy call
        the observation the policy saw and the same state observed clean, with that call's sampler noise. So the
        error is the one the perturbation's reading of the states it leads to causes; a perturbation that moves
        the state and not the reading ("gripper") has none, which the table records (action_error 0)."""
        args, net = self.args, self.net
        seeds = np.arange(REACH, REACH + args.reach_episodes)
        keys = [(t, p) for t in args.tasks for p in args.perturbations]
        paired = dict(zip(keys, self.workers.map("episode_pairs", [self.job(t, seeds, p) for t, p in keys])))
        advice = {(v["perturbation"], v["task"]): v for v in verdicts}
        rows = []
        for t in args.tasks:
            policy = self.policy(t)
            for p in args.perturbations:
                clean_images, clean_proprio, images, proprio, noise_seeds = paired[t, p]
                clean = policy.episode(clean_images, clean_proprio, noise_seeds)
                perturbed = policy.episode(images, proprio, noise_seeds)
                for source in [t, *self.sources(groups, p, t, args.tasks)]:
                    v = advice[p, source]
                    layer = int(v["actadd_layer"])
                    times = None if v["actadd_timesteps"] == "none" else [float(x) for x in v["actadd_timesteps"].split(";")]
                    actadd = wamsep.ActAdd.from_bases(self.bases, perturbation=p, task=source, layers=[layer], timesteps=times)
                    result = wamsep.action_reach(net, clean, perturbed, wamsep.Steering(net.blocks, actadd, tokens=net.action_tokens),
                                                 allow_no_error=True)
                    rows.append(wamsep.ReachRow(name, p, source, t, layer, times, 1.0, result))
        wamsep.write_reach_table(path, rows)

    def cell(self, results, model, task, perturbation, arm, successes, **extra):
        k, n = int(successes.sum()), len(successes)
        p, lo, hi = wilson(k, n)
        row = {"model": model, "task": task, "perturbation": perturbation or "clean", "arm": arm, "successes": k,
               "episodes": n, "success": p, "low": lo, "high": hi, **extra}
        results["cells"].append(row)
        self.log(f"run: {model} {task} {row['perturbation']} {arm}"
                 f"{' (source ' + extra['source'] + ')' if extra.get('source', task) != task else ''}"
                 f"{' (for ' + extra['steered_for'] + ')' if extra.get('steered_for') not in (None, perturbation) else ''}"
                 f": {k}/{n} = {p:.2f} [{lo:.2f}, {hi:.2f}]")


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def write_outcomes(path, rows):
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["model", "perturbation", "source_task", "target_task", "success_unsteered", "success_steered",
                         "n_trials"])
        for o in rows:
            writer.writerow([o["model"], o["perturbation"], o["source_task"], o["target_task"],
                             f"{o['success_unsteered']:.6f}", f"{o['success_steered']:.6f}", o["n_trials"]])
    tmp.rename(path)


def job_key(job, made_from):
    """The cache key of a job: its settings (paths by name only, so that the cache survives a moved folder) and
    what its model, bases and gains were made from."""
    settings = {k: (pathlib.Path(v).name if k in ("weights", "bases") else v) for k, v in job.items()}
    for key in ("gains", "dump"):
        if settings["arm"] and key in settings["arm"]:
            settings["arm"] = {**settings["arm"], key: pathlib.Path(settings["arm"][key]).name}
    text = json.dumps(settings, sort_keys=True) + made_from
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def lqr_setting(text):
    q, tau_r = text.split(":")
    return float(q), float(tau_r)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--smoke", action="store_true",
                        help="the CTest smoke test: one model, 2 tasks, 2 perturbations, 3 episodes a cell")
    parser.add_argument("--cli", type=pathlib.Path, default=ROOT / "build" / "cli" / "wam-separability")
    parser.add_argument("-o", "--output", type=pathlib.Path, default=ROOT / "build" / "closed_loop")
    parser.add_argument("--weights", type=pathlib.Path, default=HERE / "weights")
    parser.add_argument("--models", nargs="+", default=list(policies.ARCHITECTURES))
    parser.add_argument("--tasks", nargs="+", default=training.TASKS)
    parser.add_argument("--perturbations", nargs="+", default=list(envs.PERTURBATIONS))
    parser.add_argument("--episodes", type=int, default=100, help="test episodes per cell")
    parser.add_argument("--arm-episodes", type=int,
                        help="test episodes per steered cell, the first of the test seeds (default: --episodes)")
    parser.add_argument("--validation", type=int, default=10, help="validation episodes per arm setting tried")
    parser.add_argument("--capture", type=int, default=32, help="pairs per (task, perturbation) in the dump")
    parser.add_argument("--nominal", type=int, default=16, help="clean inputs the latent Jacobians are averaged over")
    parser.add_argument("--reach-episodes", type=int, default=8,
                        help="unsteered perturbed episodes per cell whose every policy call is a pair of the open-loop reach check")
    parser.add_argument("--layers", type=int, nargs="+", default=[1, 2], help="ActAdd / SubspaceActAdd layers tried")
    parser.add_argument("--gammas", type=float, nargs="+", default=[0.5, 1.0, 2.0], help="their strengths tried")
    parser.add_argument("--lqr-grid", type=lqr_setting, nargs="+", default=[(1.0, 1.0), (10.0, 1.0), (10.0, 100.0)],
                        metavar="Q:TAU_R", help="WA-LQR's settings tried (lqr --q, --tau-r)")
    parser.add_argument("-k", type=int, default=4)
    parser.add_argument("--gate-fpr", type=float, default=0.05,
                        help="the gated arm's false-positive rate on the dump's clean samples (it needs >= 1/fpr - 1)")
    parser.add_argument("--horizon", type=int, help="steps per episode (default: the one the model was trained for)")
    parser.add_argument("--pool", type=int, default=25, help="simulator instances per task (episodes run in lockstep)")
    parser.add_argument("--workers", type=int, default=2, help="processes running episodes")
    parser.add_argument("--cache", action="store_true",
                        help="keep each cell's successes under DIR/cells/ and reuse them (resumes an interrupted run)")
    parser.add_argument("--doc", type=pathlib.Path, default=ROOT / "docs" / "closed-loop.md")
    parser.add_argument("--no-doc", action="store_true")
    parser.add_argument("--arms-for", nargs="+", metavar="MODEL",
                        help="the models whose steered arms (and dump, verdicts, calibration) run; the others are "
                             "evaluated unsteered only (default: every model)")
    parser.add_argument("--report-only", action="store_true",
                        help="from DIR/results.json of a finished run (give its options again): rerun the calibration "
                             "with this --cli and rewrite the doc, without running any episode")
    parser.add_argument("--redo-reach", action="store_true",
                        help="with --report-only: measure the open-loop reach table again (its episodes run, unsteered) "
                             "before the calibration")
    args = parser.parse_args()
    if args.redo_reach and not args.report_only:
        parser.error("--redo-reach: expected with --report-only (a full run measures the reach table anyway)")
    if args.smoke:
        args.models, args.tasks, args.perturbations = ["joint"], training.TASKS[:2], ["camera", "proprio"]
        args.episodes, args.validation, args.capture, args.nominal, args.reach_episodes = 3, 2, 10, 4, 2
        args.layers, args.gammas, args.lqr_grid, args.pool, args.no_doc = [1], [1.0], [(1.0, 1.0)], 3, True
        args.horizon, args.gate_fpr = 40, 0.1  # 10 clean samples set a threshold at fpr >= 1/11
    started = time.time()
    if args.report_only:
        main_report_only(args)
        return
    bench = Bench(args)
    results = bench.run()
    results["times"]["total"] = time.time() - started
    bench.log(f"run: total {results['times']['total']:.1f} s")
    if not args.no_doc:
        import report
        report.write(args.doc, args, results)
        bench.log(f"run: wrote {args.doc}")


def main_report_only(args):
    results = json.loads((args.output / "results.json").read_text())
    if not args.redo_reach:
        args.workers = 1  # no episodes run
    bench = Bench(args)
    for name, info in results["models"].items():
        out = args.output
        if info.get("arms") is False:
            continue
        if args.redo_reach:
            cells.deterministic()
            bench.path, bench.net, bench.saved = bench.weights(name.removesuffix("-dit"))
            bench.basis_path = out / f"{name}-basis.h5"
            bench.bases = wamsep.read_bases(bench.basis_path)
            with bench.stage("reach"):
                bench.reach(name, info["verdicts"], read_csv(out / f"{name}-analyze" / "groups.csv"), out / f"{name}-reach.csv")
            info["reach"] = read_csv(out / f"{name}-reach.csv")
            results["times"]["reach"] = bench.times["reach"]
        bench.calibrate(info, out / f"{name}.h5", out / f"{name}-outcomes.csv", name, out / f"{name}-reach.csv")
    bench.workers.close()
    if args.redo_reach:
        results["reach_remeasured"] = True  # the doc's header says how the reach table was made
        (args.output / "results.json").write_text(json.dumps(results, indent=1, default=float))
    results["times"].setdefault("total", sum(results["times"].values()))
    import report
    report.write(args.doc, args, results)
    bench.log(f"run: recalibrated with {args.cli} and wrote {args.doc}")


if __name__ == "__main__":
    main()
