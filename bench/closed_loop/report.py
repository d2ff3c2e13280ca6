"""docs/closed-loop.md from run.py's results (written to a temporary name, then renamed)."""
import math
import pathlib
import sys

import envs

ARMS = ("ActAdd (own)", "SubspaceActAdd", "WA-LQR", "ActAdd (gated)", "ActAdd (as advised)")


def _rate(row):
    return f"{row['success']:.2f} [{row['low']:.2f}, {row['high']:.2f}]"


def _gain(on, base):
    """(gain, Newcombe's 95% interval low end) of an arm's cell over the unsteered cell of the same seeds."""
    d = on["success"] - base["success"]
    return d, d - math.hypot(on["success"] - on["low"], base["high"] - base["success"])


# As the tool's --gain-threshold default and measured_steerable: rates are counts over episodes, so a gain of
# exactly the threshold (0.6 - 0.4) may land one ulp below it and still counts.
GAIN_THRESHOLD, _RATE_ROUNDING = 0.2, 1e-12


def _measured(on, base):
    gain, low = _gain(on, base)
    return gain >= GAIN_THRESHOLD - _RATE_ROUNDING and low > 0


def _has_room(base):
    """Whether the unsteered cell leaves room for a gain of the threshold (elsewhere no arm can be measured steerable)."""
    return 1 - base["success"] >= GAIN_THRESHOLD - _RATE_ROUNDING


def _controllers(args, info, cells):
    """Each controller's verdict beside its measured gain and its clean cost, per (task, perturbation)."""
    verdicts = {(v["perturbation"], v["task"]): v for v in (info.get("verdicts_reach") or info.get("verdicts") or [])}
    if not verdicts:
        return []
    seeds = "unsteered (arm seeds)" if any(c["arm"] == "unsteered (arm seeds)" for c in cells) else "unsteered"

    def cell(task, p, arm, steered_for=None):
        return next((c for c in cells if c["task"] == task and c["perturbation"] == p and c["arm"] == arm
                     and c.get("steered_for") == steered_for), None)

    lines = ["### Verdicts per controller beside each arm's gain", "",
             "Verdicts from `predict_verdicts.csv` (with `--reach` where it ran); gain = arm − unsteered on the same "
             "test seeds, with Newcombe's 95% interval low end; clean cost = unsteered clean − the arm on clean "
             f"episodes. An arm counts as measured steerable where its gain is ≥ {GAIN_THRESHOLD:.2f} with the interval "
             "above 0.", "",
             "| perturbation | task | ActAdd verdict | ActAdd gain | clean cost | as advised: gain | clean cost | subspace verdict | "
             "SubspaceActAdd gain | WA-LQR gain | WA-LQR clean cost | gated gain | gated clean cost |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    advice = []  # where validated ActAdd is measured steerable: (advised gain >= 90% of it, its clean cost or the gate's <= 5 points)
    scores = {"ActAdd": [], "subspace (WA-LQR)": [], "subspace (SubspaceActAdd)": []}
    for task in args.tasks:
        clean = cell(task, "clean", seeds)
        for p in args.perturbations:
            v, base = verdicts.get((p, task)), cell(task, p, seeds)
            arms = {a: (cell(task, p, a, p), cell(task, "clean", a, p)) for a in ARMS}
            if v is None or base is None or any(on is None or off is None for on, off in arms.values()):
                continue

            def gain(arm):
                g, low = _gain(arms[arm][0], base)
                return f"{g:+.2f} ({low:+.2f})"

            def cost(arm):
                return f"{clean['success'] - arms[arm][1]['success']:+.2f}"

            actadd, subspace = v["actadd_verdict"], v["subspace_verdict"]
            room, measured = _has_room(base), {a: _measured(arms[a][0], base) for a in ARMS}
            for name, verdict, arm in (("ActAdd", actadd, "ActAdd (own)"), ("subspace (WA-LQR)", subspace, "WA-LQR"),
                                       ("subspace (SubspaceActAdd)", subspace, "SubspaceActAdd")):
                scores[name].append(((verdict == "steerable") == measured[arm], room, measured[arm]))
            if measured["ActAdd (own)"]:
                best = arms["ActAdd (own)"][0]["success"] - base["success"]
                advised = arms["ActAdd (as advised)"][0]["success"] - base["success"]
                costs = [clean["success"] - arms[a][1]["success"] for a in ("ActAdd (as advised)", "ActAdd (gated)")]
                advice.append((advised >= 0.9 * best, min(costs) <= 0.05))
            lines.append(f"| {p} | {task} | {actadd} | {gain('ActAdd (own)')} | {cost('ActAdd (own)')} | "
                         f"{gain('ActAdd (as advised)')} | {cost('ActAdd (as advised)')} | {subspace} | "
                         f"{gain('SubspaceActAdd')} | {gain('WA-LQR')} | {cost('WA-LQR')} | {gain('ActAdd (gated)')} | "
                         f"{cost('ActAdd (gated)')} |")
    lines += [""] + [_agreement_line(name, s) for name, s in scores.items() if s]
    if advice:
        lines += ["", f"The advised steer as printed (verdict's layer and timesteps, γ = 1) where validated ActAdd is measured "
                      f"steerable ({len(advice)} cells): ≥ 90% of the validated gain in {sum(a for a, _ in advice)}, clean cost ≤ 5 "
                      f"points (as advised, or gated) in {sum(c for _, c in advice)}, both in {sum(a and c for a, c in advice)}."]
    return lines + [""]


def _agreement_line(name, scores):
    """The verdict's agreement over every cell and over the cells with room to gain (unsteered ≤ 0.80), each beside
    the constant verdict's (the chance level an agreement must beat)."""
    def part(subset):
        n, agree, measured = len(subset), sum(a for a, _, _ in subset), sum(m for _, _, m in subset)
        constant = max(measured, n - measured)
        return f"{agree}/{n} ({100 * agree / n:.0f}%; the constant verdict {100 * constant / n:.0f}%)" if n else "none"
    room = [s for s in scores if s[1]]
    return (f"Agreement of the {name} verdict with its arm measured steerable: {part(scores)} of the cells; "
            f"{part(room)} of the {len(room)} with room to gain (unsteered ≤ {1 - GAIN_THRESHOLD:.2f}).")


def _settings(row):
    if "layer" in row:
        return f"layer {row['layer']}, γ {row['gamma']:g}"
    if "q" in row:
        return f"q {row['q']:g}, τ_R {row['tau_r']:g}"
    return ""


def _header(args, results):
    command = "PYTHONPATH=build/python .venv/bin/python bench/closed_loop/run.py " + " ".join(
        a for a in sys.argv[1:] if a not in ("--report-only", "--redo-reach"))
    lines = ["# The closed-loop benchmark: measured outcomes", "",
             "Written by `bench/closed_loop/run.py` (do not edit by hand; rerun it). This run's command, from the "
             "repository root:", "", "```sh", command.strip(), "```", "",
             *(["The calibration (`analyze --outcomes`, with and without `--reach`) was then rerun on the same outcomes by "
                "the same command with `--report-only` and a newer CLI (no episode rerun).", ""]
               if getattr(args, "report_only", False) and not results.get("reach_remeasured") else []),
             *(["The open-loop reach table was then measured again (its unsteered episodes run; no steered episode) and "
                "the calibration rerun on the same outcomes by the same command with `--report-only --redo-reach` and a "
                "newer CLI.", ""] if results.get("reach_remeasured") else []),
             f"Tasks: {', '.join(args.tasks)} (MetaWorld v3, goal observable, object and goal positions randomised per "
             f"seed; horizon {results.get('horizon', '?')} steps, an episode ends at MetaWorld's success flag). "
             f"Test episodes per cell: {args.episodes} (seeds 400000+)"
             + (f", {args.arm_episodes} per steered cell (the first {args.arm_episodes} of those seeds; a measured gain "
                "compares the unsteered episodes of the same seeds)" if args.arm_episodes and args.arm_episodes < args.episodes else "")
             + f"; validation: {args.validation} episodes per "
             f"setting tried (seeds 300000+); dump: {args.capture} pairs per (task, perturbation) (seeds 200000+); "
             f"latent Jacobians on {args.nominal} nominal clean inputs (seeds 250000+). Success with Wilson 95% "
             "intervals in brackets.", "",
             "Free parameters, chosen per (model, task, perturbation, arm) on the validation seeds only (the first "
             f"of equal rates wins): ActAdd and SubspaceActAdd layer from {args.layers} × γ from {args.gammas}; "
             f"WA-LQR `lqr --setpoint nominal --lambda 0` with (q, τ_R) from "
             f"{[(q, t) for q, t in args.lqr_grid]}, the chunk τ advanced per sampler call. The source arm "
             "(ActAdd with another task's vector) uses the target's chosen layer and γ; so does the gated arm (ActAdd applied "
             "only to the samples whose contrast coordinate at that layer says perturbed, `wamsep.Gated`, per sample and "
             f"step, the threshold at false-positive rate {args.gate_fpr:g} on the dump's clean samples).", "",
             "| perturbation | kind | what |", "|---|---|---|"]
    for name in args.perturbations:
        kind, what = envs.PERTURBATIONS[name]
        lines.append(f"| {name} | {kind} | {what} |")
    return lines + [""]


def _unsteered_table(args, cells):
    conditions = ["clean", *args.perturbations]
    lines = ["| task | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for task in args.tasks:
        rates = [next(_rate(c) for c in cells if c["task"] == task and c["perturbation"] == p and c["arm"] == "unsteered")
                 for p in conditions]
        lines.append(f"| {task} | " + " | ".join(rates) + " |")
    return lines + [""]


def _success_table(args, cells, task):
    lines = [f"#### {task}", "",
             "| perturbation | unsteered | " + " | ".join(f"{a}: perturbed | {a}: clean" for a in ARMS) + " |",
             "|---|---|" + "---|---|" * len(ARMS)]
    def unsteered(p):
        rates = [_rate(c) for c in cells if c["task"] == task and c["perturbation"] == p and c["arm"] == "unsteered"]
        paired = [_rate(c) for c in cells if c["task"] == task and c["perturbation"] == p and c["arm"] == "unsteered (arm seeds)"]
        return rates[0] + (f"; {paired[0]} on the arms' seeds" if paired else "")

    lines.append(f"| clean | {unsteered('clean')} |" + " |" * (2 * len(ARMS)))
    for p in args.perturbations:
        row = [p, unsteered(p)]
        for arm in ARMS:
            steered = [c for c in cells if c["task"] == task and c["arm"] == arm and c.get("steered_for") == p]
            on = next(c for c in steered if c["perturbation"] == p)
            off = next(c for c in steered if c["perturbation"] == "clean")
            row += [f"{_rate(on)} ({_settings(on)})", _rate(off)]
        lines.append("| " + " | ".join(row) + " |")
    return lines + [""]


def _bars(args, cells):
    clean = {c["task"]: c for c in cells if c["perturbation"] == "clean" and c["arm"] == "unsteered"}
    costs = {p: max(clean[c["task"]]["success"] - c["success"] for c in cells
                    if c["perturbation"] == p and c["arm"] == "unsteered") for p in args.perturbations}
    ok_clean = all(c["success"] >= 0.9 for c in clean.values())
    ok_cost = all(v >= 0.3 for v in costs.values())
    return ["Issue 27's bars on these figures: clean success ≥ 0.90 on every task: "
            + ("yes" if ok_clean else "**no**") + " (" + ", ".join(f"{t} {c['success']:.2f}" for t, c in clean.items())
            + "); every perturbation costs ≥ 30 points on some task: " + ("yes" if ok_cost else "**no**")
            + " (largest cost per perturbation: " + ", ".join(f"{p} {100 * v:+.0f}" for p, v in costs.items())
            + " points).", ""]


def _verdicts(info):
    """Today's `predict` (through `analyze DUMP --outcomes`) on the measured outcomes: each predictor's verdict
    beside the gain, then every predictor's agreement and calibration side by side."""
    lines = ["### The tool's verdicts beside the measured gains", "",
             "`analyze DUMP --outcomes` (its `predict_outcomes.csv`): per outcome, the verdict of each predictor "
             "(`contrast` is the default, `hinge` the paper's rule) on whether the source's vector serves the target, "
             "and the measured gain = ActAdd success − unsteered success on the same test seeds, with its 95% "
             f"interval (Newcombe). Measured steerable = gain ≥ {GAIN_THRESHOLD:.2f} with the interval above 0.", ""]
    rows = info.get("outcome_rows_reach") or info.get("outcome_rows") or []
    predictors = [c[:-len("_verdict")] for c in (rows[0] if rows else {}) if c.endswith("_verdict")]
    if rows:
        head = ["perturbation", "source → target", *[f"{p} verdict" for p in predictors], "measured gain", "measured"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for o in rows:
            gain = float(o["gain"])
            interval = f" [{float(o['gain_low']):+.2f}, {float(o['gain_high']):+.2f}]" if "gain_low" in o else ""
            measured = {"true": "steerable", "false": "not steerable"}.get(o.get("measured_steerable", ""), "—")
            lines.append(f"| {o['perturbation']} | {o['source_task']} → {o['target_task']} | "
                         + " | ".join(o[f"{p}_verdict"] for p in predictors)
                         + f" | {gain:+.2f}{interval} | {measured} |")
    else:
        lines.append(f"No outcomes were scored: {info.get('calibration_error', 'analyze --outcomes wrote none')}")
    lines += ["", "### Every predictor on the same outcomes (`predict_predictors.csv`)", ""]
    table = info.get("predictors_reach") or info.get("predictors") or []
    if table:
        lines += ["With room to gain: the outcomes whose unsteered success leaves room for the gain threshold "
                  f"(1 − unsteered ≥ {GAIN_THRESHOLD:.2f}); elsewhere \"not steerable\" is right by construction.", "",
                  "Fit on other tasks: each target task's outcomes judged by the threshold on the predictor's value that "
                  "agrees most often on the other tasks' outcomes (its own threshold set aside; ties go to \"never "
                  "steerable\"); fitted rule: the same fit on all outcomes (in-sample).", "",
                  "| predictor | n | verdict agrees | constant verdict agrees | with room: agrees | constant | "
                  "fit on other tasks: agrees | fitted rule | Pearson r | Spearman ρ | LOO RMSE | caveat |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for p in table:
            constant = f"{100 * float(p['constant_agreement']):.0f}%" if "constant_agreement" in p else "—"
            room = f"{p['room_agree']}/{p['room_n']}" if "room_n" in p else "—"
            room_constant = (f"{100 * float(p['room_constant_agreement']):.0f}%"
                             if "room_n" in p and int(p["room_n"]) else "—")
            held_out = (f"{p['task_held_out_agree']}/{p['n']}" if int(p.get("task_folds", "0")) > 1 else "—")
            fitted = (f"{p['fitted_rule']} ({p['fitted_agree']}/{p['n']})" if "fitted_rule" in p else "—")
            lines.append(f"| {p['predictor']} | {p['n']} | {int(p['agree'])}/{p['n']} ({100 * float(p['agreement']):.0f}%) | {constant} | "
                         f"{room} | {room_constant} | {held_out} | {fitted} | "
                         f"{float(p['pearson_r']):+.3f} | {float(p['spearman_rho']):+.3f} | {float(p['loo_rmse']):.3f} | "
                         f"{p['caveat'] or '—'} |")
    reach = info.get("reach") or []
    if reach:
        lines += ["", "### Open-loop reach of the advised steer (`wamsep.action_reach`, no environment)", "",
                  "ActAdd at the verdict's layer and timesteps, γ = 1. The pairs: along unsteered episodes under the "
                  "perturbation (held-out seeds), at every policy call the observation the policy saw and the same state "
                  "observed clean, with that call's sampler noise. Reach = the share of the perturbation's action error the "
                  "steer removes, clean change = how far it moves clean actions (in units of that error); 95% bootstrap "
                  "intervals. \"No action error\": the perturbed readings gave the clean actions (the perturbation moved "
                  "the state, not what the policy reads), so there is nothing to remove.", "",
                  "| perturbation | source → target | layer | pairs | action error | reach | clean change |",
                  "|---|---|---|---|---|---|---|"]
        for r in reach:
            if r.get("reach", "") == "":
                lines.append(f"| {r['perturbation']} | {r['source_task']} → {r['task']} | {r['layer']} | {r['pairs']} | "
                             "0 | no action error | — |")
                continue
            error = f"{float(r['action_error']):.3f}" if r.get("action_error") else "—"
            lines.append(f"| {r['perturbation']} | {r['source_task']} → {r['task']} | {r['layer']} | {r['pairs']} | {error} | "
                         f"{float(r['reach']):+.2f} [{float(r['reach_low']):+.2f}, {float(r['reach_high']):+.2f}] | "
                         f"{float(r['clean_change']):.2f} [{float(r['clean_change_low']):.2f}, {float(r['clean_change_high']):.2f}] |")
    lines += ["", "### The hinge loss's calibration (paper Fig. 7; `predict_calibration.csv`)", ""]
    cal = info.get("calibration") or []
    if cal:
        keys = [k for k in ("model", "n", "pearson_r", "pearson_p", "spearman_rho", "spearman_p", "loo_rmse", "caveat")
                if k in cal[0]] or list(cal[0])
        lines += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        for row in cal:
            lines.append("| " + " | ".join(str(row.get(k, "")) for k in keys) + " |")
    else:
        lines.append(f"No calibration: {info.get('calibration_error', 'analyze --outcomes wrote none')}")
    return lines + [""]


def write(path, args, results):
    path = pathlib.Path(path)
    lines = _header(args, results)
    for model, info in results["models"].items():
        cells = [c for c in results["cells"] if c["model"] == model]
        lines += [f"## {model}", "",
                  f"Behaviour-cloned on {info['demos']} expert demos per task"
                  + "".join(f" ({info['demos'] * k} for {t})" for t, k in info.get("demo_factor", {}).items())
                  + f" ({info['iterations']} iterations): "
                  f"{info['seconds_train']:.0f} s of training on this machine's CPU"
                  + (f", after {info['seconds_collect']:.0f} s collecting the demos" if info.get("seconds_collect") else "")
                  + ".", "", "### Success per arm (test seeds)", "",
                  "Each steered arm on the perturbed episodes and, with the same controller, on clean ones (what "
                  "steering costs where nothing is wrong).", ""]
        if info.get("arms") is False:
            lines += _unsteered_table(args, cells)
            lines += _bars(args, cells)
            lines += ["This model was evaluated unsteered only in this run (`--arms-for` named the others): no arm, "
                      "dump, verdict or calibration for it here.", ""]
            continue
        for task in args.tasks:
            lines += _success_table(args, cells, task)
        lines += _bars(args, cells)
        lines += _controllers(args, info, cells)
        lines += _verdicts(info)
    lines += ["## Time per stage (seconds, this machine, 2 cores shared)", ""]
    if getattr(args, "cache", False):
        lines += ["With `--cache`, the stages that run episodes (evaluate, select, steer) count only the cells this "
                  "invocation computed; cells kept from an earlier invocation of the same command cost nothing here.", ""]
    lines += ["| stage | s |", "|---|---|"]
    for stage, seconds in results["times"].items():
        lines.append(f"| {stage} | {seconds:.0f} |")
    lines.append("")
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text("\n".join(lines))
    tmp.rename(path)
