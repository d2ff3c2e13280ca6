"""wamsep.action_reach (issue 29, item 5) on the small DiT with an input tap: a pass-through module
inserted before block 0 (layer 0 of the hooked list), whose output is the sequence the blocks read.

- The gripper perturbation adds `strength` to the proprio entry the linear proprio embedding reads, so it
  moves the proprio token by the same vector in every sample. ActAdd at the tap on that token with the
  measured mean contrast (clean - perturbed, recorded with wamsep.Recorder) undoes it exactly: the
  steered perturbed actions equal the clean ones up to float32 rounding, reach = 1 within 1e-4.
- Steering the action tokens instead, at the last block (every step, the mean contrast measured there),
  leaves the proprio token perturbed; every block of the next denoising steps re-reads it through
  attention, and the contrast is not one vector across samples there: reach well below the tap's.
- A zero vector at the tap changes nothing: reach = 0 and clean change = 0 exactly.
- Each number equals a numpy re-implementation of the definition on actions sampled here, under the
  same hooks, and the bootstrap interval is the percentile interval of the same resamples.
"""
import unittest

import numpy as np

from wamsep_testing import require_torch

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402


class Tap(torch.nn.Module):
    def forward(self, x, c):
        return x


MODEL = TinyDiT(seed=0)
MODEL.blocks.insert(0, Tap())  # layer 0: the blocks' input; blocks 1 .. 6: TinyDiT's six
N = 16
CLEAN = episodes(MODEL, 0, N, seed=1)
PERTURBED = episodes(MODEL, 0, N, seed=1, perturbation="gripper")
PROPRIO = [MODEL.proprio_token]


def pooled(inputs, tokens):
    sink = wamsep.MemorySink()
    with wamsep.Recorder(MODEL.blocks, sink, timesteps=MODEL.timesteps, tokens=tokens) as recorder:
        with recorder.sample("pos", "task_0", "gripper"):
            MODEL.sample(inputs, steps=recorder.steps(MODEL.timesteps))
    return sink.arrays("gripper", "task_0", "pos").astype(np.float64)  # [N, L, T, D]


def contrast(tokens, layer):
    """{(layer, timestep): mean(clean - perturbed)} at one layer."""
    d = (pooled(CLEAN, tokens) - pooled(PERTURBED, tokens)).mean(0)[layer]
    return {(layer, t): d[s] for s, t in enumerate(MODEL.timesteps)}


def actions(inputs, controller=None, tokens=None):
    if controller is None:
        return MODEL.sample(inputs).double().numpy().reshape(N, -1)
    with wamsep.Steering(MODEL.blocks, controller, tokens=tokens) as steering:
        return MODEL.sample(inputs, steps=steering.steps(MODEL.timesteps)).double().numpy().reshape(N, -1)


class ActionReach(unittest.TestCase):
    def test_a_steer_that_undoes_an_input_offset_reaches_all_of_the_error(self):
        vectors = contrast(PROPRIO, 0)
        offset = MODEL.proprio_embed.weight[:, -1].detach().double().numpy()  # the gripper entry's column, strength 1
        for v in vectors.values():
            np.testing.assert_allclose(v, -offset, atol=1e-5)  # one vector: the embedding's column
        result = wamsep.action_reach(MODEL, CLEAN, PERTURBED, wamsep.Steering(MODEL.blocks, wamsep.ActAdd(vectors),
                                                                               tokens=PROPRIO))
        self.assertEqual(result.pairs, N)
        self.assertGreater(result.reach, 1 - 1e-4)
        self.assertLessEqual(result.reach, 1.0)
        self.assertGreater(result.reach_interval[0], 1 - 1e-4)
        self.assertGreater(result.clean_change, 0.3)  # the open-loop shift moves clean actions too
        self.assertIn("reach 1.000", str(result))

    def test_a_steer_at_the_last_block_reaches_less_because_later_steps_reread_the_input(self):
        last = len(MODEL.blocks) - 1
        steering = wamsep.Steering(MODEL.blocks, wamsep.ActAdd(contrast(MODEL.action_tokens, last)),
                                   tokens=MODEL.action_tokens)
        result = wamsep.action_reach(MODEL, CLEAN, PERTURBED, steering)
        print(f"last block, action tokens: {result}")
        self.assertLess(result.reach, 0.5)
        self.assertLess(result.reach_interval[1], 0.9)

    def test_a_zero_steer_reaches_nothing(self):
        zero = wamsep.ActAdd({0: np.zeros(MODEL.dim)})
        result = wamsep.action_reach(MODEL, CLEAN, PERTURBED, wamsep.Steering(MODEL.blocks, zero, tokens=PROPRIO))
        self.assertEqual(result.reach, 0.0)
        self.assertEqual(result.clean_change, 0.0)
        self.assertEqual(result.reach_interval, (0.0, 0.0))
        np.testing.assert_array_equal(result.residual, result.error)

    def test_the_numbers_follow_the_definition(self):
        vectors = {key: 0.5 * v for key, v in contrast(PROPRIO, 0).items()}
        controller = wamsep.ActAdd(vectors)
        result = wamsep.action_reach(MODEL, CLEAN, PERTURBED, wamsep.Steering(MODEL.blocks, controller, tokens=PROPRIO),
                                     seed=3, bootstrap=500, level=0.9)
        a, p = actions(CLEAN), actions(PERTURBED)
        a_s, p_s = actions(CLEAN, controller, PROPRIO), actions(PERTURBED, controller, PROPRIO)
        error, residual, shift = (np.linalg.norm(x - a, axis=1) for x in (p, p_s, a_s))
        np.testing.assert_allclose(result.error, error, rtol=1e-12)
        np.testing.assert_allclose(result.residual, residual, rtol=1e-12)
        np.testing.assert_allclose(result.shift, shift, rtol=1e-12)
        self.assertAlmostEqual(result.reach, 1 - residual.sum() / error.sum(), places=12)
        self.assertAlmostEqual(result.clean_change, shift.sum() / error.sum(), places=12)
        self.assertTrue(0.2 < result.reach < 0.95, result)  # half the offset: part of the error
        picks = np.random.default_rng(3).integers(0, N, size=(500, N))
        values = 1 - residual[picks].sum(1) / error[picks].sum(1)
        np.testing.assert_allclose(result.reach_interval, np.percentile(values, [5, 95]), rtol=1e-12)
        self.assertLessEqual(result.reach_interval[0], result.reach)
        self.assertLessEqual(result.reach, result.reach_interval[1])

    def test_misuse_is_an_error_naming_it(self):
        steering = wamsep.Steering(MODEL.blocks, wamsep.ActAdd({0: np.zeros(MODEL.dim)}), tokens=PROPRIO)
        with self.assertRaisesRegex(TypeError, "expected a wamsep.Steering"):
            wamsep.action_reach(MODEL, CLEAN, PERTURBED, wamsep.ActAdd({0: np.zeros(MODEL.dim)}))
        with steering:
            with self.assertRaisesRegex(RuntimeError, "attached already"):
                wamsep.action_reach(MODEL, CLEAN, PERTURBED, steering)
        with self.assertRaisesRegex(ValueError, "no action error"):
            wamsep.action_reach(MODEL, CLEAN, CLEAN, steering)
        with self.assertRaisesRegex(ValueError, "one shape"):
            wamsep.reach_from_actions(np.zeros((3, 4)), np.ones((3, 4)), np.zeros((3, 4)), np.zeros((2, 4)))


if __name__ == "__main__":
    unittest.main(verbosity=2)
