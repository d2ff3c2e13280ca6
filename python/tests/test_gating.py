"""wamsep.Gated (issue 29, item 6) on the small DiT.

- False positives: gates at block 2 (every timestep) from 100 clean samples at fpr = 0.05, the camera
  direction from their 100 perturbed pairs; on 200 held-out clean inputs the gate applies the correction
  in at most fpr + 0.065 of the (sample, step) decisions. The tolerance: given the calibration samples,
  a step's false-positive rate is Beta(5, 96)-distributed (rank r = ceil(0.95 * 101) = 96 of 100; mean
  0.0495, s.d. 0.021); 0.115 is about its 99.5% quantile, and 200 test samples add a binomial s.d. of
  0.007 to the mean over the 5 steps.
- A clear offset: with an input tap before block 0 (as in test_reach.py), the gripper perturbation at
  strength 3 moves the proprio token by 3 times the embedding's column in every sample, 6 clean s.d.s
  along it (the entry's clean s.d. is 0.5): every perturbed (sample, step) is gated on, and ActAdd's undo
  applied through the gate gives the clean actions (action_reach's reach = 1 within 1e-4) while it
  moves the clean actions by at most fpr + tolerance of what the ungated ActAdd moves them.
- The decisions equal a numpy re-computation of the coordinates at the first step (nothing is steered
  before it), and samples gated off get exactly nothing added.
"""
import math
import unittest

import numpy as np

from wamsep_testing import WORK, require_torch

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

FPR, TOLERANCE = 0.05, 0.065
MODEL = TinyDiT(seed=0)
LAYER = 2


def pooled(model, inputs, tokens, controller=()):
    sink = wamsep.MemorySink()
    with wamsep.Steering(model.blocks, list(controller), tokens=tokens) as steering, \
         wamsep.Recorder(model.blocks, sink, timesteps=model.timesteps, tokens=tokens, clock=steering.clock) as recorder:
        with recorder.sample("pos", "task_0", "p"):
            model.sample(inputs, steps=recorder.steps(model.timesteps))
    return sink.arrays("p", "task_0", "pos").astype(np.float64)  # [N, L, T, D]


class Tap(torch.nn.Module):
    def forward(self, x, c):
        return x


class Gating(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        A = MODEL.action_tokens
        cls.clean = pooled(MODEL, episodes(MODEL, 0, 100, seed=11), A)
        cls.perturbed = pooled(MODEL, episodes(MODEL, 0, 100, seed=11, perturbation="camera"), A)
        cls.keys = [(LAYER, t) for t in MODEL.timesteps]
        cls.vectors = {(LAYER, t): cls.clean[:, LAYER, s].mean(0) - cls.perturbed[:, LAYER, s].mean(0)
                       for s, t in enumerate(MODEL.timesteps)}

    def gated(self, record=True):
        clean = {(LAYER, t): self.clean[:, LAYER, s] for s, t in enumerate(MODEL.timesteps)}
        perturbed = {(LAYER, t): self.perturbed[:, LAYER, s] for s, t in enumerate(MODEL.timesteps)}
        return wamsep.Gated.from_samples(wamsep.ActAdd(self.vectors), clean, perturbed, fpr=FPR, record=record)

    def test_the_threshold_is_the_conformal_quantile_of_the_clean_coordinates(self):
        gate = self.gated().gates.get(LAYER, MODEL.timesteps[1])
        x = self.clean[:, LAYER, 1]
        m = self.perturbed[:, LAYER, 1].mean(0) - x.mean(0)
        scores = np.sort((x - x.mean(0)) @ (m / np.linalg.norm(m)))
        self.assertEqual(gate.threshold, scores[math.ceil(0.95 * 101) - 1])
        self.assertEqual((gate.clean_samples, gate.fpr), (100, FPR))
        with self.assertRaisesRegex(ValueError, "needs at least 19"):
            wamsep.Gate.fit(x[:18], m, FPR)
        with self.assertRaisesRegex(ValueError, "mean contrast is 0"):
            wamsep.Gate.fit(x, np.zeros_like(m), FPR)

    def test_on_clean_inputs_it_applies_nothing_but_at_the_false_positive_rate(self):
        gated = self.gated()
        held_out = episodes(MODEL, 0, 200, seed=12)
        with wamsep.Steering(MODEL.blocks, gated, tokens=MODEL.action_tokens) as steering:
            MODEL.sample(held_out, steps=steering.steps(MODEL.timesteps))
        on, seen = gated.applied
        self.assertEqual(seen, 200 * len(MODEL.timesteps))
        print(f"clean held-out: gated on in {on} of {seen} (sample, step) decisions at fpr {FPR}")
        self.assertLessEqual(on / seen, FPR + TOLERANCE)
        # the first step's decisions are the numpy coordinates of the unsteered run (nothing steered before)
        unsteered = pooled(MODEL, held_out, MODEL.action_tokens)[:, LAYER, 0]
        t, layer, decided, scores = gated.log[0]
        gate = gated.gates.get(LAYER, t)
        self.assertEqual((t, layer), (MODEL.timesteps[0], LAYER))
        np.testing.assert_allclose(scores, gate.coordinates(unsteered), atol=1e-5)
        margin = np.abs(gate.coordinates(unsteered) - gate.threshold) > 1e-4
        np.testing.assert_array_equal(decided[margin], (gate.coordinates(unsteered) > gate.threshold)[margin])

    def test_samples_gated_off_get_nothing(self):
        gated = self.gated()
        held_out = episodes(MODEL, 0, 40, seed=13, perturbation="camera")
        steered = pooled(MODEL, held_out, MODEL.action_tokens, [gated])
        unsteered = pooled(MODEL, held_out, MODEL.action_tokens)
        t, layer, decided, _ = gated.log[0]
        self.assertTrue(decided.any() and not decided.all(), decided)
        step0 = steered[:, LAYER, 0] - unsteered[:, LAYER, 0]
        np.testing.assert_array_equal(step0[~decided], 0.0)
        np.testing.assert_allclose(step0[decided], np.broadcast_to(self.vectors[LAYER, t], step0[decided].shape), atol=1e-5)

    def test_a_clear_offset_is_gated_on_and_corrected(self):
        model = TinyDiT(seed=0)
        model.blocks.insert(0, Tap())
        P = [model.proprio_token]
        clean = {(0, t): pooled(model, episodes(model, 0, 60, seed=21), P)[:, 0, s] for s, t in enumerate(model.timesteps)}
        shifted = pooled(model, episodes(model, 0, 60, seed=21, perturbation="gripper", strength=3.0), P)
        vectors = {key: x.mean(0) - shifted[:, 0, s].mean(0) for s, (key, x) in enumerate(clean.items())}
        actadd = wamsep.ActAdd(vectors)
        gated = wamsep.Gated.from_samples(wamsep.ActAdd(vectors), clean, directions={k: -v for k, v in vectors.items()},
                                          fpr=FPR)
        pairs = (episodes(model, 0, 30, seed=22), episodes(model, 0, 30, seed=22, perturbation="gripper", strength=3.0))
        ungated = wamsep.action_reach(model, *pairs, wamsep.Steering(model.blocks, actadd, tokens=P))
        result = wamsep.action_reach(model, *pairs, wamsep.Steering(model.blocks, gated, tokens=P))
        print(f"gated: {result}\nungated: {ungated}")
        self.assertGreater(result.reach, 1 - 1e-4)
        self.assertLessEqual(result.clean_change, (FPR + TOLERANCE) * ungated.clean_change)
        self.assertGreater(ungated.clean_change, 0.3)

    def test_from_dump_reads_the_pos_and_neg_sets(self):
        import h5py

        path = WORK / "gate_dump.h5"
        with wamsep.DumpWriter(path, model="tiny-dit", module="action", layers=range(len(MODEL.blocks)),
                               timesteps=MODEL.timesteps) as dump:
            dump.append("camera", "task_0", "pos", self.clean.astype(np.float32))
            dump.append("camera", "task_0", "neg", self.perturbed.astype(np.float32))
        gated = wamsep.Gated.from_dump(wamsep.ActAdd(self.vectors), path, perturbation="camera", task="task_0",
                                       layers=[LAYER])
        ours = self.gated()
        for t in MODEL.timesteps:
            a, b = gated.gates.get(LAYER, t), ours.gates.get(LAYER, t)
            np.testing.assert_allclose(a.direction, b.direction, atol=1e-5)
            self.assertAlmostEqual(a.threshold, b.threshold, places=4)
        with self.assertRaisesRegex(ValueError, "layer 9 is not among"):
            wamsep.Gated.from_dump(wamsep.ActAdd(self.vectors), path, perturbation="camera", task="task_0", layers=[9])
        with self.assertRaisesRegex(ValueError, "gate_dump.h5:/perturbations/noise/task_0"):
            wamsep.Gated.from_dump(wamsep.ActAdd(self.vectors), path, perturbation="noise", task="task_0", layers=[LAYER])
        self.assertTrue(h5py.is_hdf5(path))

    def test_a_correction_without_a_gate_is_an_error(self):
        gated = wamsep.Gated(wamsep.ActAdd({3: np.ones(MODEL.dim)}), {LAYER: self.gated().gates.get(LAYER, 999.0)})
        with self.assertRaisesRegex(RuntimeError, "layer 3 .* no gate"):
            with wamsep.Steering(MODEL.blocks, gated, tokens=MODEL.action_tokens) as steering:
                MODEL.sample(episodes(MODEL, 0, 2, seed=1), steps=steering.steps(MODEL.timesteps))


if __name__ == "__main__":
    unittest.main(verbosity=2)
