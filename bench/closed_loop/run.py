"""The closed-loop benchmark in one command: trained DiT diffusion policies on MetaWorld tasks, their success
under perturbations, unsteered and steered, and the tool's predictions checked against those outcomes.

    .venv/bin/python bench/closed_loop/run.py [--smoke] [--cli build/cli/wam-separability] [-o DIR]

Stages (each timed): train (only if bench/closed_loop/weights/<model>.pt is missing), evaluate (clean and
perturbed success, unsteered), capture (a dump of paired clean / perturbed inputs with wamsep.Recorder),
analyze (the tool's verdicts), basis (ActAdd vectors), select (each arm's layer and gamma on validation
seeds only), steer (test seeds: each arm on perturbed and on clean inputs), outcomes (the --outcomes CSV:
own-task and source -> target rows), calibrate (analyze DUMP --outcomes). Writes DIR (default
build/closed_loop) and, unless --smoke or --no-doc, docs/closed-loop.md.

Reproducibility: seeds are fixed (demos 100000+, capture 200000+, validation 300000+, test 400000+; the
sampler's initial noise per call from the episode seed and chunk index), OMP / OpenBLAS / MKL and torch run one thread
with torch.use_deterministic_algorithms(True), and MuJoCo is deterministic on one machine.
"""
import os

# Bit-identical reruns need one thread in every numeric library, set before numpy and torch load:
# with OMP's default thread count the dump's activations differed in the last bits between two runs
# (max 5e-6) though torch.set_num_threads(1) was called; with OMP_NUM_THREADS=1 they are identical.
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import csv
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

import envs  # noqa: E402
import policy as policies  # noqa: E402
import train as training  # noqa: E402
import wamsep  # noqa: E402

CAPTURE, VALIDATION, TEST = 200000, 300000, 400000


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
        self.tasks = {}
        self.log_lines = []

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

    def task(self, name):
        if name not in self.tasks:
            self.tasks[name] = envs.Task(name, self.args.pool)
        return self.tasks[name]

    def cli(self, *args, check=True):
        command = [str(self.args.cli), *map(str, args)]
        result = subprocess.run(command, capture_output=True, text=True)
        if check and result.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} exited {result.returncode}: {result.stderr.strip()}")
        return result

    # --- policies -------------------------------------------------------------------------------
    def model(self, architecture):
        path = self.args.weights / f"{architecture}.pt"
        if not path.exists():
            with self.stage("train"):
                saved = training.train(architecture, self.args.tasks, pool={n: self.task(n) for n in self.args.tasks},
                                       log=self.log)
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_name(f".{path.name}.partial")
                torch.save(saved, tmp)
                tmp.rename(path)
        model, saved = training.load(path)
        if saved["tasks"][:len(self.args.tasks)] != self.args.tasks[:len(saved["tasks"])] or \
                not set(self.args.tasks) <= set(saved["tasks"]):
            raise SystemExit(f"run: {path} was trained on {saved['tasks']}, not on {self.args.tasks}")
        return model, saved

    def horizon(self, saved):
        return self.args.horizon or saved["horizon"]

    def policy(self, model, saved, task_name):
        return policies.Policy(model, saved["proprio_mean"], saved["proprio_std"], saved["tasks"].index(task_name))

    def episodes(self, model, saved, task_name, seeds, perturbation, steering=None):
        policy = self.policy(model, saved, task_name)
        task = self.task(task_name)
        if steering is None:
            return envs.rollouts(task, seeds, policy, perturbation=perturbation, horizon=self.horizon(saved),
                                 chunk=saved["chunk"])
        controller, layers = steering
        with wamsep.Steering(model.blocks, controller, tokens=model.action_tokens) as hooks:
            policy.steps = lambda: hooks.steps(model.timesteps)
            return envs.rollouts(task, seeds, policy, perturbation=perturbation, horizon=self.horizon(saved),
                                 chunk=saved["chunk"], on_chunk=lambda k: hooks.rollout())

    # --- capture --------------------------------------------------------------------------------
    def capture(self, name, model, saved, path):
        """Paired inputs: for each capture seed, the clean and the perturbed observation of the episode's
        first state (for "gripper" the perturbed start itself), the same sampler noise for both."""
        args = self.args
        with wamsep.DumpWriter(path, model=name, module="blocks (action tokens)", layers=range(len(model.blocks)),
                               timesteps=model.timesteps) as dump, \
                wamsep.Recorder(model.blocks, dump, tokens=model.action_tokens) as recorder:
            for task_name in args.tasks:
                task = self.task(task_name)
                policy = self.policy(model, saved, task_name)
                policy.steps = lambda: recorder.steps(model.timesteps)
                seeds = np.arange(CAPTURE, CAPTURE + args.capture)
                for perturbation in args.perturbations:
                    for side, p in (("pos", None), ("neg", perturbation)):
                        images, proprios = [], []
                        for first in range(0, len(seeds), len(task.envs)):
                            for i, s in enumerate(seeds[first:first + len(task.envs)]):
                                task.reset(i, s, p)
                                image, proprio = envs.observe(task, i, p, np.random.default_rng([int(s), 99]))
                                images.append(image), proprios.append(proprio)
                        with recorder.sample(side, task_name, perturbation):
                            policy(np.array(images), np.array(proprios), seeds * 1000)

    # --- the chain ------------------------------------------------------------------------------
    def run(self):
        args = self.args
        torch.set_num_threads(1)
        torch.use_deterministic_algorithms(True)
        results = {"cells": [], "outcomes": [], "models": {}}
        test = np.arange(TEST, TEST + args.episodes)
        val = np.arange(VALIDATION, VALIDATION + args.validation)
        for architecture in args.models:
            model, saved = self.model(architecture)
            name = f"{architecture}-dit"
            info = {"seconds_train": saved["seconds_total"], "iterations": saved["iterations"], "demos": saved["demos"]}
            results["models"][name] = info
            unsteered = {}
            with self.stage("evaluate"):
                for task_name in args.tasks:
                    for perturbation in [None, *args.perturbations]:
                        s = self.episodes(model, saved, task_name, test, perturbation)
                        unsteered[task_name, perturbation] = s
                        self.cell(results, name, task_name, perturbation, "unsteered", s)
            dump = self.out / f"{name}.h5"
            with self.stage("capture"):
                if dump.exists():
                    dump.unlink()
                self.capture(name, model, saved, dump)
            with self.stage("analyze"):
                self.cli("inspect", dump)
                report = self.out / f"{name}-analyze"
                self.cli("analyze", dump, "-o", report)
                verdicts = read_verdicts(report / "predict.csv")
                info["verdicts"] = verdicts
            with self.stage("basis"):
                basis = self.out / f"{name}-basis.h5"
                self.cli("basis", dump, "-k", args.k, "-o", basis)
                bases = wamsep.read_bases(basis)
            chosen = {}
            with self.stage("select"):
                for task_name in args.tasks:
                    for perturbation in args.perturbations:
                        best = None
                        for layer in args.layers:
                            for gamma in args.gammas:
                                controller = wamsep.ActAdd.from_bases(bases, perturbation=perturbation, task=task_name,
                                                                      layers=[layer], gamma=gamma)
                                rate = self.episodes(model, saved, task_name, val, perturbation,
                                                     steering=(controller, [layer])).mean()
                                if best is None or rate > best[0]:
                                    best = (rate, layer, gamma)
                        chosen[task_name, perturbation] = best
                        self.log(f"run: {name} {task_name} {perturbation}: ActAdd layer {best[1]} gamma {best[2]} "
                                 f"(validation success {best[0]:.2f} on {len(val)} seeds)")
            info["chosen"] = {f"{t}|{p}": {"layer": c[1], "gamma": c[2], "validation_success": c[0]}
                              for (t, p), c in chosen.items()}
            with self.stage("steer"):
                for target in args.tasks:
                    for perturbation in args.perturbations:
                        _, layer, gamma = chosen[target, perturbation]
                        for source in args.tasks:
                            arm = "actadd (own)" if source == target else "actadd (other task's vector)"
                            controller = wamsep.ActAdd.from_bases(bases, perturbation=perturbation, task=source,
                                                                  layers=[layer], gamma=gamma)
                            s = self.episodes(model, saved, target, test, perturbation, steering=(controller, [layer]))
                            self.cell(results, name, target, perturbation, arm, s, layer=layer, gamma=gamma, source=source)
                            c = self.episodes(model, saved, target, test, None, steering=(controller, [layer]))
                            self.cell(results, name, target, None, arm, c, layer=layer, gamma=gamma, source=source,
                                      steered_for=perturbation)
                            results["outcomes"].append({
                                "model": name, "perturbation": perturbation, "source_task": source, "target_task": target,
                                "success_unsteered": unsteered[target, perturbation].mean(),
                                "success_steered": s.mean(), "n_trials": len(s)})
            with self.stage("outcomes"):
                outcomes = self.out / f"{name}-outcomes.csv"
                write_outcomes(outcomes, [o for o in results["outcomes"] if o["model"] == name])
            with self.stage("calibrate"):
                calibrated = self.out / f"{name}-calibrated"
                result = self.cli("analyze", dump, "--outcomes", outcomes, "-o", calibrated, check=False)
                if result.returncode == 0:
                    info["calibration"] = read_csv(calibrated / "predict_calibration.csv")
                    info["outcome_rows"] = read_csv(calibrated / "predict_outcomes.csv")
                elif "are all equal" in result.stderr:  # e.g. every gain 0 (the smoke test's few episodes)
                    info["calibration"], info["calibration_error"] = [], result.stderr.strip()
                    self.log(f"run: {name}: no calibration: {result.stderr.strip()}")
                else:
                    raise RuntimeError(f"analyze --outcomes exited {result.returncode}: {result.stderr.strip()}")
        results["times"] = self.times
        (self.out / "results.json").write_text(json.dumps(results, indent=1, default=float))
        return results

    def cell(self, results, model, task, perturbation, arm, successes, **extra):
        k, n = int(successes.sum()), len(successes)
        p, lo, hi = wilson(k, n)
        row = {"model": model, "task": task, "perturbation": perturbation or "clean", "arm": arm, "successes": k,
               "episodes": n, "success": p, "low": lo, "high": hi, **extra}
        results["cells"].append(row)
        self.log(f"run: {model} {task} {row['perturbation']} {arm}"
                 f"{' (source ' + extra['source'] + ')' if extra.get('source', task) != task else ''}"
                 f"{' (for ' + extra['steered_for'] + ')' if 'steered_for' in extra else ''}: {k}/{n} = {p:.2f} "
                 f"[{lo:.2f}, {hi:.2f}]")


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_verdicts(path):
    return [{k: row.get(k) for k in ("model", "perturbation", "source_task", "target_task", "mean_hinge_loss", "verdict",
                                     "reason")} for row in read_csv(path)]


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


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--smoke", action="store_true", help="the CTest smoke test: 2 tasks, 2 perturbations, 3 episodes a cell")
    parser.add_argument("--cli", type=pathlib.Path, default=ROOT / "build" / "cli" / "wam-separability")
    parser.add_argument("-o", "--output", type=pathlib.Path, default=ROOT / "build" / "closed_loop")
    parser.add_argument("--weights", type=pathlib.Path, default=HERE / "weights")
    parser.add_argument("--models", nargs="+", default=["joint"])
    parser.add_argument("--tasks", nargs="+", default=training.TASKS)
    parser.add_argument("--perturbations", nargs="+", default=["camera", "gripper", "proprio", "noise"])
    parser.add_argument("--episodes", type=int, default=50, help="test episodes per cell")
    parser.add_argument("--validation", type=int, default=10, help="validation episodes per (layer, gamma) tried")
    parser.add_argument("--capture", type=int, default=24, help="pairs per (task, perturbation) in the dump")
    parser.add_argument("--layers", type=int, nargs="+", default=[1, 3])
    parser.add_argument("--gammas", type=float, nargs="+", default=[0.5, 1.0])
    parser.add_argument("-k", type=int, default=4)
    parser.add_argument("--horizon", type=int, help="steps per episode (default: the one the model was trained for)")
    parser.add_argument("--pool", type=int, default=10, help="simulator instances per task (episodes run in lockstep)")
    parser.add_argument("--doc", type=pathlib.Path, default=ROOT / "docs" / "closed-loop.md")
    parser.add_argument("--no-doc", action="store_true")
    args = parser.parse_args()
    if args.smoke:
        args.perturbations, args.episodes, args.validation, args.capture = ["camera", "proprio"], 3, 2, 10
        args.layers, args.gammas, args.pool, args.no_doc = [1], [1.0], 3, True
        args.horizon = 40
    started = time.time()
    bench = Bench(args)
    results = bench.run()
    results["times"]["total"] = time.time() - started
    bench.log(f"run: total {results['times']['total']:.1f} s")
    if not args.no_doc:
        import report
        report.write(args.doc, args, results)
        bench.log(f"run: wrote {args.doc}")


if __name__ == "__main__":
    main()
