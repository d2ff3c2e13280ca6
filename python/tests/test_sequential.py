"""wamsep.sequential_vectors (issue 29, item 4) on the small DiT in float64, camera perturbation, ActAdd at
blocks 1 and 3 at every timestep, gamma = 1:
- vectors measured sequentially (block 3's on activations already steered at block 1 and at the earlier
  steps) move the perturbed mean onto the clean mean at every steered (block, timestep): the gap left at
  block 3 is below 1e-9 of the unsteered gap (float64 rounding; the blocks between are not linear);
- vectors measured each on unsteered activations (what the `basis` command's ActAdd a is) stack: at
  block 3 the steered mean passes the clean one (its component along the unsteered gap is below -0.3 of
  that gap at every timestep) and its distance to the clean mean is at least 0.5 of the unsteered gap;
- in float32 the sequential gap is within 1e-4 of the unsteered one (relative), and gamma = 0.5
  measured and applied together leave half the gap at the first steered point.
"""
import unittest

import numpy as np

from wamsep_testing import require_torch

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.sequential import _Means  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

LAYERS, LAST = [1, 3], 3


def as_double(batch):
    return {k: (v.double() if v.is_floating_point() else v) for k, v in batch.items()}


def means(model, inputs, controller=()):
    """{(layer, timestep): the batch mean of the pooled action tokens}, under the controller."""
    m = _Means(range(len(model.blocks)))
    with wamsep.Steering(model.blocks, list(controller), tokens=model.action_tokens) as steering, \
         wamsep.Steering(model.blocks, m, tokens=model.action_tokens, clock=steering.clock):
        model.sample(inputs, steps=steering.steps(model.timesteps))
    return m.means


class Sequential(unittest.TestCase):
    def check(self, model, clean, perturbed, tolerance):
        c, p = means(model, clean), means(model, perturbed)
        vectors = wamsep.sequential_vectors(model, clean, perturbed, LAYERS)
        self.assertEqual(sorted(vectors), sorted((l, t) for l in LAYERS for t in model.timesteps))
        steered = means(model, perturbed, [wamsep.ActAdd(vectors)])
        naive = means(model, perturbed, [wamsep.ActAdd({(l, t): c[l, t] - p[l, t] for l in LAYERS
                                                        for t in model.timesteps})])
        for t in model.timesteps:
            gap = p[LAST, t] - c[LAST, t]
            for layer in LAYERS:
                left = np.linalg.norm(steered[layer, t] - c[layer, t]) / np.linalg.norm(p[layer, t] - c[layer, t])
                self.assertLess(left, tolerance, (layer, t))
            over = naive[LAST, t] - c[LAST, t]
            self.assertLess(over @ gap / (gap @ gap), -0.3, t)
            self.assertGreater(np.linalg.norm(over) / np.linalg.norm(gap), 0.5, t)
        return vectors

    def test_float64_sequential_vectors_land_on_the_clean_mean_and_naive_ones_overshoot(self):
        model = TinyDiT(seed=0).double()
        clean, perturbed = (as_double(episodes(model, 0, 16, seed=1, perturbation=p)) for p in (None, "camera"))
        self.check(model, clean, perturbed, 1e-9)

    def test_float32_within_rounding(self):
        model = TinyDiT(seed=0)
        clean, perturbed = (episodes(model, 0, 16, seed=1, perturbation=p) for p in (None, "camera"))
        self.check(model, clean, perturbed, 1e-4)

    def test_gamma_is_measured_as_applied(self):
        model = TinyDiT(seed=0).double()
        clean, perturbed = (as_double(episodes(model, 0, 16, seed=1, perturbation=p)) for p in (None, "camera"))
        c, p = means(model, clean), means(model, perturbed)
        vectors = wamsep.sequential_vectors(model, clean, perturbed, LAYERS, gamma=0.5)
        first = (LAYERS[0], model.timesteps[0])
        np.testing.assert_allclose(vectors[first], c[first] - p[first], rtol=1e-12)
        steered = means(model, perturbed, [wamsep.ActAdd(vectors, gamma=0.5)])
        np.testing.assert_allclose(steered[first] - c[first], 0.5 * (p[first] - c[first]), atol=1e-12)
        with self.assertRaisesRegex(ValueError, r"layers: \[7\] not among"):
            wamsep.sequential_vectors(model, clean, perturbed, [7])


if __name__ == "__main__":
    unittest.main(verbosity=2)
