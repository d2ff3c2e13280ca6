"""docs/closed-loop.md from run.py's results (written to a temporary name, then renamed)."""
import pathlib
import sys

from envs import PERTURBATIONS as _PERTURBATIONS

PERTURBATION_NAMES = sorted(_PERTURBATIONS)


def _cell(row):
    return f"{row['success']:.2f} [{row['low']:.2f}, {row['high']:.2f}]"


def write(path, args, results):
    path = pathlib.Path(path)
    lines = ["# The closed-loop benchmark: measured outcomes", "",
             "Written by `bench/closed_loop/run.py` (do not edit by hand; rerun it). This run's command, from the "
             "repository root:", "", "```sh",
             "PYTHONPATH=build/python .venv/bin/python bench/closed_loop/run.py " + " ".join(sys.argv[1:]), "```", "",
             f"Tasks: {', '.join(args.tasks)} (MetaWorld v3, goal observable, object and goal positions randomised per "
             f"seed). Perturbations: {', '.join(args.perturbations)}. Test episodes per cell: {args.episodes} "
             f"(seeds 400000+), validation: {args.validation} per (layer, gamma) tried (seeds 300000+), dump: "
             f"{args.capture} pairs per (task, perturbation) (seeds 200000+). ActAdd's layer is chosen from "
             f"{args.layers} and gamma from {args.gammas} on validation seeds only; the source arm uses the target's "
             "chosen layer and gamma with the source task's vector. Success: Wilson 95% intervals in brackets.", ""]
    lines += ["**Scope of this run, against issue 27's full specification** (stated by the script from its "
              f"arguments): {len(args.tasks)} tasks (the issue asks ≥ 6), {len(results['models'])} model(s) "
              f"({', '.join(results['models'])}; the issue asks two architectures: `policy.CrossDiT` is in the code "
              f"but {'was run' if 'cross-dit' in results['models'] else 'has no committed weights and was not run'}), "
              f"{len(args.perturbations)} perturbations (≥ 6 asked; envs.py defines {len(PERTURBATION_NAMES)}), "
              f"{args.episodes} test episodes per cell (≥ 100 asked), arms unsteered and ActAdd (own vector, other "
              "task's vector); SubspaceActAdd and WA-LQR are not among the arms yet. The wide intervals below are "
              "what that many episodes give.", ""]
    import envs
    lines += ["| perturbation | kind | what |", "|---|---|---|"]
    for name in args.perturbations:
        kind, what = envs.PERTURBATIONS[name]
        lines.append(f"| {name} | {kind} | {what} |")
    lines.append("")
    for model, info in results["models"].items():
        cells = [c for c in results["cells"] if c["model"] == model]
        arms = []
        for c in cells:
            if c["arm"] not in arms:
                arms.append(c["arm"])
        lines += [f"## {model}", "",
                  f"Trained by behaviour cloning on {info['demos']} expert demos per task, {info['iterations']} "
                  f"iterations, {info['seconds_train']:.0f} s on this machine's CPU.", "",
                  "### Success per arm (test seeds)", "",
                  "| task | perturbation | " + " | ".join(arms) + " |", "|---|---|" + "---|" * len(arms)]
        for task in args.tasks:
            for perturbation in ["clean", *args.perturbations]:
                row = [task, perturbation]
                for arm in arms:
                    if perturbation == "clean" and arm != "unsteered":
                        found = [c for c in cells if c["task"] == task and c["perturbation"] == "clean" and c["arm"] == arm]
                        row.append("<br>".join(f"{c['steered_for']}'s: {_cell(c)}" + (f" (from {c['source']})" if c.get("source", task) != task else "")
                                               for c in found))
                    else:
                        found = [c for c in cells if c["task"] == task and c["perturbation"] == perturbation and c["arm"] == arm]
                        row.append("<br>".join(_cell(c) + (f" (layer {c['layer']}, γ {c['gamma']:g}"
                                                            + (f", from {c['source']}" if c.get("source", task) != task else "")
                                                            + ")" if "layer" in c else "") for c in found))
                lines.append("| " + " | ".join(row) + " |")
        clean = {c["task"]: c for c in cells if c["perturbation"] == "clean" and c["arm"] == "unsteered"}
        costs = {p: max(clean[c["task"]]["success"] - c["success"] for c in cells
                        if c["perturbation"] == p and c["arm"] == "unsteered") for p in args.perturbations}
        lines += ["", "Issue 27's bars, checked on these figures: clean success ≥ 0.90 on every task: "
                  + ("yes" if all(c["success"] >= 0.9 for c in clean.values()) else "**no** ("
                     + ", ".join(f"{t} {c['success']:.2f}" for t, c in clean.items()) + ")")
                  + "; every perturbation costs ≥ 30 points on some task: "
                  + ("yes" if all(v >= 0.3 for v in costs.values()) else "**no**") + " (largest cost per perturbation: "
                  + ", ".join(f"{p} {100 * v:+.0f}" for p, v in costs.items()) + " points)."]
        lines += ["", "### The tool's verdicts beside the measured gains", "",
                  "`analyze` on the dump (its `predict.csv`); gain = success steered − unsteered on the test seeds.", "",
                  "| perturbation | source → target | mean hinge loss | verdict | measured gain |", "|---|---|---|---|---|"]
        gains = {(o["perturbation"], o["source_task"], o["target_task"]): o["success_steered"] - o["success_unsteered"]
                 for o in results["outcomes"] if o["model"] == model}
        verdict_of = {(v["perturbation"], v["source_task"], v["target_task"]): v for v in info["verdicts"]}
        scored = []
        for (p, s, t), gain in gains.items():
            v = verdict_of.get((p, s, t))
            if v is not None:
                scored.append((v["verdict"] == "steerable", gain >= 0.2))
                lines.append(f"| {p} | {s} → {t} | {float(v['mean_hinge_loss']):.3f} | {v['verdict']} | {gain:+.2f} |")
            else:  # a source -> target pair the grouping did not put together: predict makes no claim on it
                lines.append(f"| {p} | {s} → {t} | — | no group (no prediction) | {gain:+.2f} |")
        if scored:
            agree = sum(a == b for a, b in scored) / len(scored)
            lines += ["", f"Agreement of the verdict (steerable) with a measured gain ≥ 0.2, over the {len(scored)} "
                      f"outcomes predict has a row for: {100 * agree:.0f}%."]
        lines += ["", "### Calibration (`analyze DUMP --outcomes`, its predict_calibration.csv)", ""]
        cal = info["calibration"]
        if cal:
            keys = [k for k in ("model", "n", "pearson_r", "pearson_p", "spearman_rho", "spearman_p", "loo_rmse", "caveat")
                    if k in cal[0]] or list(cal[0])
            lines += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
            for row in cal:
                lines.append("| " + " | ".join(str(row.get(k, "")) for k in keys) + " |")
        lines.append("")
    lines += ["## Time per stage (seconds, this machine, 2 cores shared)", "", "| stage | s |", "|---|---|"]
    for stage, seconds in results["times"].items():
        lines.append(f"| {stage} | {seconds:.0f} |")
    lines.append("")
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text("\n".join(lines))
    tmp.rename(path)
