"""predict --reach (docs/method.md, "Reach: the verdict with the model at hand"): the replayed steers that
wamsep.write_reach_table writes join the activation verdicts. On a dump made here, two tasks carry the same
consistent offset hidden in a large spread (both ActAdd-steerable from the activations): a replay that
removes most of the action error and leaves clean actions alone keeps the verdict, one that removes little
or moves clean actions far turns it to "not steerable" with the reason; a task without a replay keeps its
activation-only verdict; a replay whose perturbed inputs gave the clean actions (no action error) turns it
too; --outcomes calibrates the reach predictor beside the others and fits each predictor's threshold on the
outcomes; a damaged file is a one-line error naming it."""
import csv
import unittest

import numpy as np

import wamsep
from wamsep.dump_writer import DumpWriter
from wamsep_testing import WORK, run_cli
from test_paired_contrast import make_row


def measured(reach, clean_change, pairs=40, seed=0):
    """An ActionReach whose reach and clean change are about the given values (actions made to measure)."""
    rng = np.random.default_rng(seed)
    clean = rng.standard_normal((pairs, 8))
    error = rng.standard_normal((pairs, 8))
    perturbed = clean + error
    steered = clean + (1 - reach) * error  # residual = (1 - reach) |error|
    clean_steered = clean + clean_change * error
    return wamsep.reach_from_actions(clean, perturbed, clean_steered, steered, bootstrap=400, seed=seed)


class ReachVerdicts(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rng = np.random.default_rng(3)
        dim, n = 16, 24
        e0 = np.eye(dim)[0]
        cls.dump = WORK / "reach_verdicts.h5"
        with DumpWriter(cls.dump, model="m", module="blocks", layers=[0, 1], timesteps=[0.0]) as writer:
            for task in ("good", "weak", "harsh", "unmeasured"):
                quiet_pos, quiet_neg = make_row(n, dim, 10.0, 0 * e0, rng, independent=True)
                pos, neg = make_row(n, dim, 10.0, e0, rng)
                writer.append("camera", task, "pos", np.stack([quiet_pos, pos], axis=1)[:, :, None, :])
                writer.append("camera", task, "neg", np.stack([quiet_neg, neg], axis=1)[:, :, None, :])
        cls.reach = WORK / "reach.csv"
        rows = [wamsep.ReachRow("m", "camera", "good", "good", 1, [0.0], 1.0, measured(0.9, 0.1)),
                wamsep.ReachRow("m", "camera", "weak", "weak", 1, None, 1.0, measured(0.2, 0.1)),
                wamsep.ReachRow("m", "camera", "harsh", "harsh", 1, [0.0], 1.0, measured(0.9, 1.5))]
        wamsep.write_reach_table(cls.reach, rows)

    def verdicts(self, prefix, *extra):
        result = run_cli("predict", self.dump, "-o", WORK / prefix, "--permutations", "20", "--seed", "5", *extra)
        with open(WORK / f"{prefix}_verdicts.csv") as f:
            return {r["task"]: r for r in csv.DictReader(f)}, result

    def test_the_replay_decides_where_it_was_measured(self):
        before, _ = self.verdicts("activation")
        for task in ("good", "weak", "harsh", "unmeasured"):
            self.assertEqual(before[task]["actadd_verdict"], "steerable", before[task]["actadd_reason"])
        after, result = self.verdicts("joined", "--reach", self.reach)
        self.assertEqual(after["good"]["actadd_verdict"], "steerable", after["good"]["actadd_reason"])
        self.assertIn("reaches the actions", after["good"]["actadd_reason"])
        self.assertEqual(after["weak"]["actadd_verdict"], "not steerable")
        self.assertIn("removes too little", after["weak"]["actadd_reason"])
        self.assertEqual(after["harsh"]["actadd_verdict"], "not steerable")
        self.assertIn("moves clean actions too far", after["harsh"]["actadd_reason"])
        self.assertEqual(after["unmeasured"]["actadd_verdict"], "steerable")
        self.assertEqual(after["unmeasured"]["actadd_reach_measured"], "false")
        for task in ("good", "weak", "harsh"):
            self.assertEqual(after[task]["actadd_activation_steerable"], "true")
            self.assertEqual(after[task]["actadd_reach_measured"], "true")
        with open(self.reach) as f:
            written = {r["task"]: r for r in csv.DictReader(f)}
        self.assertEqual(float(after["weak"]["actadd_reach_low"]), float(written["weak"]["reach_low"]))
        self.assertEqual(written["weak"]["timesteps"], "all")
        self.assertIn("with --reach", result.stdout)
        # stricter options turn the good one too; the options are recorded in predict.json
        strict, _ = self.verdicts("strict", "--reach", self.reach, "--min-reach", "0.95")
        self.assertEqual(strict["good"]["actadd_verdict"], "not steerable")
        self.assertIn('"min_reach"', (WORK / "strict.json").read_text())

    def test_a_replay_with_no_action_error_turns_the_verdict(self):
        # The perturbed inputs give the clean actions (a perturbation of the state, not of what the model reads):
        # there is nothing to remove, so the steer cannot help, whatever the activations' contrast says.
        same = np.random.default_rng(1).standard_normal((12, 8))
        none = wamsep.reach_from_actions(same, same, same + 0.3, same + 0.3, bootstrap=50, allow_no_error=True)
        self.assertTrue(none.no_action_error)
        self.assertIn("no action error", str(none))
        with self.assertRaises(wamsep.NoActionError):
            wamsep.reach_from_actions(same, same, same + 0.3, same + 0.3, bootstrap=50)
        table = WORK / "reach_none.csv"
        wamsep.write_reach_table(table, [wamsep.ReachRow("m", "camera", "good", "good", 1, [0.0], 1.0, none)])
        with open(table) as f:
            row = next(csv.DictReader(f))
        self.assertEqual((row["action_error"], row["pairs"], row["reach"], row["clean_change_high"]), ("0.0", "12", "", ""))
        after, _ = self.verdicts("none", "--reach", table)
        self.assertEqual(after["good"]["actadd_verdict"], "not steerable")
        self.assertIn("action error 0", after["good"]["actadd_reason"])
        self.assertEqual(after["good"]["actadd_no_action_error"], "true")
        self.assertEqual(after["weak"]["actadd_no_action_error"], "false")
        # a ratio beside action_error 0 contradicts it: refused, naming the file and the column
        contradiction = WORK / "reach_none_bad.csv"
        head, first = table.read_text().splitlines()
        cells = first.split(",")
        cells[head.split(",").index("reach")] = "0.5"
        contradiction.write_text("\n".join([head, ",".join(cells)]) + "\n")
        result = run_cli("predict", self.dump, "--reach", contradiction, "-o", WORK / "none_bad", "--permutations", "20",
                         check=False)
        self.assertNotEqual(result.returncode, 0)
        self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)
        self.assertIn(str(contradiction), result.stderr)
        self.assertIn("column 'reach': expected empty where action_error is 0", result.stderr)
        # a measured replay's action_error is its mean error per pair
        with open(self.reach) as f:
            written = {r["task"]: r for r in csv.DictReader(f)}
        self.assertAlmostEqual(float(written["good"]["action_error"]), float(measured(0.9, 0.1).error.mean()), places=12)

    def test_outcomes_calibrate_the_reach_predictor(self):
        outcomes = WORK / "reach_outcomes.csv"
        # weak: unsteered 0.85, so no room for a gain of 0.2 whatever the steer does
        gains = {"good": (0.2, 0.9), "weak": (0.85, 0.9), "harsh": (0.5, 0.3), "unmeasured": (0.3, 0.7)}
        with open(outcomes, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["model", "perturbation", "source_task", "target_task", "success_unsteered", "success_steered", "n_trials"])
            for task, (u, s) in gains.items():
                w.writerow(["m", "camera", task, task, u, s, 50])
        run_cli("predict", self.dump, "--reach", self.reach, "--outcomes", outcomes, "-o", WORK / "cal", "--permutations", "20")
        with open(WORK / "cal_predictors.csv") as f:
            predictors = {r["predictor"]: r for r in csv.DictReader(f)}
        self.assertEqual(set(predictors), {"hinge", "contrast", "reach"})
        self.assertEqual(predictors["reach"]["n"], "3")  # the three replayed cases
        self.assertEqual(predictors["reach"]["agree"], "3")  # good (+0.7) yes; weak (+0.05), harsh (-0.2) no
        self.assertEqual(predictors["contrast"]["agree"], "2")  # every case steerable: good and unmeasured agree
        # with room to gain (unsteered <= 0.8): good and harsh for reach; good, harsh and unmeasured for contrast
        self.assertEqual((predictors["reach"]["room_n"], predictors["reach"]["room_agree"]), ("2", "2"))
        self.assertEqual((predictors["contrast"]["room_n"], predictors["contrast"]["room_agree"]), ("3", "2"))
        self.assertAlmostEqual(float(predictors["contrast"]["room_constant_agreement"]), 2 / 3)
        self.assertIn("with room to gain, the constant verdict 'steerable' agrees as often or more (2/3)",
                      predictors["contrast"]["caveat"])
        self.assertNotIn("with room to gain", predictors["reach"]["caveat"])
        # the threshold the outcomes support: good and harsh replay alike (reach 0.9 both), so no threshold on the
        # reach tells them apart and none beats "never" (2/3); held out by task, each fold's rule is fit on the others
        self.assertTrue(predictors["reach"]["fitted_rule"].startswith("never steerable"), predictors["reach"]["fitted_rule"])
        self.assertEqual(predictors["reach"]["fitted_agree"], "2")
        self.assertEqual(predictors["reach"]["task_folds"], "3")
        self.assertEqual(predictors["reach"]["perturbation_folds"], "1")
        self.assertEqual(predictors["reach"]["perturbation_held_out_agree"], "0")  # one perturbation: no held-out test
        with open(WORK / "cal_outcomes.csv") as f:
            points = {r["target_task"]: r for r in csv.DictReader(f)}
        self.assertEqual(points["good"]["measured_steerable"], "true")
        self.assertEqual(points["weak"]["measured_steerable"], "false")
        self.assertEqual(points["unmeasured"]["reach_verdict"], "no value")
        self.assertLess(float(points["good"]["gain_low"]), 0.7)
        self.assertGreater(float(points["good"]["gain_low"]), 0)

    def test_a_damaged_file_is_one_line_naming_it(self):
        bad = WORK / "bad_reach.csv"
        bad.write_text("model,perturbation,task\nm,camera,good\n")
        result = run_cli("predict", self.dump, "--reach", bad, "-o", WORK / "bad", "--permutations", "20", check=False)
        self.assertNotEqual(result.returncode, 0)
        self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)
        self.assertIn(str(bad), result.stderr)
        self.assertIn("source_task", result.stderr)
        self.assertFalse((WORK / "bad_verdicts.csv").exists())
        inverted = WORK / "inverted_reach.csv"
        text = self.reach.read_text().splitlines()
        head, first = text[0].split(","), text[1].split(",")
        first[head.index("reach_low")] = "0.99"
        inverted.write_text("\n".join([text[0], ",".join(first)]) + "\n")
        result = run_cli("predict", self.dump, "--reach", inverted, "-o", WORK / "inv", "--permutations", "20", check=False)
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("reach_low <= reach <= reach_high", result.stderr)


if __name__ == "__main__":
    unittest.main()
