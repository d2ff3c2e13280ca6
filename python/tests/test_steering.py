"""Steering with the tool's outputs: a `basis` file read by name (wamsep.read_bases), ActAdd at
gamma = 1 on the noise direction moves the perturbed run's mean activation at the steered layer onto
the clean one, by exactly gamma * a within a derived float32 bound; gamma = 0.5 halves the distance;
nothing before the steered (layer, timestep) changes; the subspace controllers move the pooled
activation by V e^z, and to a target in the subspace's coordinates.

The tolerance. The hook adds a (float64, rounded to float32: |a32 - a| <= u|a|, u = 2^-24) to each
of the R selected tokens h_r (float32: each sum rounded, u|h_r + a|), and the recorder pools the R
tokens in float32 (a sum of R terms and a division: (R + 1) u max|term| at first order). So a
sample's steered pooled value p' and its unsteered one p (pooled the same way from the same h_r)
satisfy, per component,
    |p' - (p + a)| <= u |a| + (R + 1) u (max_r |h_r| + |a|) + (R + 1) u max_r |h_r|
                   <= (R + 2) u (2 max|h| + |a|) =: tol_shift.
The mean over samples (taken in float64 here) keeps the bound. Against the clean mean: a is the
basis' mean of the rows pos_rows - neg_rows (float32 differences, u max|d| each, then a float64
mean), and the stored pooled values are float32 means of the same rows ((R + 1) u max|h| each), so
    |mean(p') - mean(x+)| <= tol_shift + u max|d| + 2 (R + 1) u max|h| =: tol_clean.
"""
import unittest

import numpy as np

from wamsep_testing import WORK, capture_dit, require_torch, run_cli

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT  # noqa: E402

U = 2.0 ** -24
MODEL = TinyDiT(seed=0)
DUMP, BASES = WORK / "noise.h5", WORK / "noise_basis.h5"
N = 12
BATCHES = capture_dit(DUMP, MODEL, tasks=1, n=N, perturbations=("noise",))
run_cli("basis", DUMP, "--perturbations", "noise", "-k", "4", "-o", BASES)
LAYER, STEP = 3, 1                     # the steered block, and the position of its timestep
TIMESTEP = MODEL.timesteps[STEP]       # 749
R = MODEL.chunk                        # the action tokens pooled and steered


def run(controllers, side_batch="noise"):
    """The noise run under the controllers: its pooled [N, L, T, D] and rows [N, L, T, R, D], float32."""
    sink = wamsep.MemorySink()
    with wamsep.Steering(MODEL.blocks, controllers, tokens=MODEL.action_tokens) as steering, \
         wamsep.Recorder(MODEL.blocks, sink, timesteps=MODEL.timesteps, tokens=MODEL.action_tokens, rows=True,
                         clock=steering.clock) as recorder:
        with recorder.sample("neg", "task_0", "noise"):
            MODEL.sample(BATCHES[side_batch], steps=recorder.steps(MODEL.timesteps))
    return sink.arrays("noise", "task_0", "neg").astype(np.float64), sink.rows("noise", "task_0", "neg").astype(np.float64)


UNSTEERED, UNSTEERED_ROWS = run([])
import h5py  # noqa: E402

with h5py.File(DUMP) as f:
    CLEAN = f["perturbations/noise/task_0/pos"][()].astype(np.float64)
    CLEAN_ROWS = f["perturbations/noise/task_0/pos_rows"][()].astype(np.float64)
    STORED_NEG = f["perturbations/noise/task_0/neg"][()]


class Steering(unittest.TestCase):
    def basis(self):
        return wamsep.read_bases(BASES).get(perturbation="noise", task="task_0", layer=LAYER, timestep=TIMESTEP)

    def test_the_basis_file_reads_by_name(self):
        bases = wamsep.read_bases(BASES)
        self.assertEqual(len(bases), len(MODEL.blocks) * len(MODEL.timesteps))
        b = self.basis()
        self.assertEqual((b.V.shape, b.V.dtype, b.rank, b.model, b.layers.tolist()), ((MODEL.dim, 4), np.float32, 4, "tiny-dit", [LAYER]))
        np.testing.assert_allclose(b.V.T.astype(np.float64) @ b.V, np.eye(4), atol=1e-6)
        d = CLEAN_ROWS[:, LAYER, STEP] - UNSTEERED_ROWS[:, LAYER, STEP]
        np.testing.assert_allclose(b.actadd, d.mean(axis=(0, 1)), rtol=0, atol=8 * U * np.abs(d).max())
        np.testing.assert_allclose(b.ez, b.V.T.astype(np.float64) @ b.actadd, atol=1e-5)
        np.testing.assert_array_equal(UNSTEERED.astype(np.float32), STORED_NEG)  # the run is the captured one
        with self.assertRaisesRegex(KeyError, "no basis with perturbation='camera'"):
            bases.get(perturbation="camera", layer=LAYER, timestep=TIMESTEP)
        with self.assertRaisesRegex(KeyError, "5 bases match"):
            bases.get(layer=LAYER)

    def test_actadd_moves_the_mean_by_gamma_a(self):
        b = self.basis()
        a = b.actadd
        h_max = max(np.abs(UNSTEERED_ROWS[:, LAYER, STEP]).max(), np.abs(CLEAN_ROWS[:, LAYER, STEP]).max())
        tol_shift = (R + 2) * U * (2 * h_max + np.abs(a).max())
        d_max = np.abs(CLEAN_ROWS[:, LAYER, STEP] - UNSTEERED_ROWS[:, LAYER, STEP]).max()
        tol_clean = tol_shift + U * d_max + 2 * (R + 1) * U * h_max
        before = np.linalg.norm(UNSTEERED[:, LAYER, STEP].mean(0) - CLEAN[:, LAYER, STEP].mean(0))
        for gamma in (1.0, 0.5):
            controller = wamsep.ActAdd.from_bases(wamsep.read_bases(BASES), perturbation="noise", task="task_0",
                                                  layers=[LAYER], timesteps=[TIMESTEP], gamma=gamma)
            steered, _ = run(controller)
            shift = steered[:, LAYER, STEP] - UNSTEERED[:, LAYER, STEP]
            self.assertLessEqual(np.abs(shift - gamma * a).max(), tol_shift)          # every sample moves by gamma a
            mean = steered[:, LAYER, STEP].mean(0)
            after = np.linalg.norm(mean - CLEAN[:, LAYER, STEP].mean(0))
            print(f"gamma {gamma}: |mean(neg) - mean(pos)| at layer {LAYER}, t {TIMESTEP:g}: {before:.4f} -> {after:.3g} "
                  f"(predicted {(1 - gamma) * before:.4f}); max |shift - gamma a| {np.abs(shift - gamma * a).max():.2g} "
                  f"<= {tol_shift:.2g}")
            predicted = CLEAN[:, LAYER, STEP].mean(0) - (1 - gamma) * a
            self.assertLessEqual(np.abs(mean - predicted).max(), tol_clean)
            self.assertAlmostEqual(after / before, 1 - gamma, delta=np.sqrt(MODEL.dim) * tol_clean / before)
            # Nothing before the steered block at that step, nor at any earlier step, changes.
            np.testing.assert_array_equal(steered[:, :LAYER, STEP], UNSTEERED[:, :LAYER, STEP])
            np.testing.assert_array_equal(steered[:, :, :STEP], UNSTEERED[:, :, :STEP])
            self.assertFalse(np.array_equal(steered[:, LAYER + 1:, STEP], UNSTEERED[:, LAYER + 1:, STEP]))

    def test_subspace_controllers(self):
        b = self.basis()
        bases = wamsep.read_bases(BASES)
        h_max = np.abs(UNSTEERED_ROWS[:, LAYER, STEP]).max()
        # ActAdd inside the subspace: the pooled activation moves by V e^z.
        steered, _ = run(wamsep.SubspaceActAdd.from_bases(bases, perturbation="noise", task="task_0", layers=[LAYER],
                                                          timesteps=[TIMESTEP]))
        shift = b.V.astype(np.float64) @ b.ez
        tol = (R + 2) * U * (2 * h_max + np.abs(shift).max())
        self.assertLessEqual(np.abs(steered[:, LAYER, STEP] - UNSTEERED[:, LAYER, STEP] - shift).max(), tol)
        # Feedback in the subspace's coordinates (the shape of a WA-LQR controller): gain 1 puts every
        # sample's z = V'x on the clean mean's.
        V = b.V.astype(np.float64)
        target = V.T @ CLEAN[:, LAYER, STEP].mean(0)
        steered, _ = run(wamsep.SubspaceFeedback.from_bases(bases, perturbation="noise", task="task_0", layers=[LAYER],
                                                            timesteps=[TIMESTEP], target=target, gain=1.0))
        z = steered[:, LAYER, STEP] @ V
        scale = np.abs(UNSTEERED[:, LAYER, STEP]).max() + np.abs(target).max()
        self.assertLessEqual(np.abs(z - target).max(), 4 * (R + 2) * U * MODEL.dim * scale)
        # ... and leaves the orthogonal complement where it was.
        P = np.eye(MODEL.dim) - V @ V.T
        np.testing.assert_allclose(steered[:, LAYER, STEP] @ P, UNSTEERED[:, LAYER, STEP] @ P, atol=4 * (R + 2) * U * MODEL.dim * scale)

    def test_a_controller_of_ones_own(self):
        class Recording(wamsep.Controller):
            """A stateful controller: what WA-LQR needs (reset per rollout, the context at every hook)."""

            def __init__(self):
                self.seen, self.resets = [], 0

            def reset(self):
                self.resets += 1

            def correction(self, context):
                self.seen.append((context.layer, context.timestep, tuple(context.pooled.shape)))
                return None

        controller = Recording()
        steering = wamsep.Steering(MODEL.blocks, controller, tokens=MODEL.action_tokens)
        steering.rollout()
        with steering:
            MODEL.sample({k: v[:2] for k, v in BATCHES["noise"].items()}, steps=steering.steps(MODEL.timesteps))
        self.assertEqual(controller.resets, 1)
        self.assertEqual(controller.seen[:2], [(0, 999.0, (2, MODEL.dim)), (1, 999.0, (2, MODEL.dim))])
        self.assertEqual(len(controller.seen), len(MODEL.blocks) * len(MODEL.timesteps))
        self.assertEqual(sum(len(m._forward_hooks) for m in MODEL.blocks), 0)

        class Wrong(wamsep.Controller):
            def correction(self, context):
                return np.zeros(3)

        with self.assertRaisesRegex(ValueError, r"a correction of shape \(3,\) for a block output of \(2, 21, 32\)"):
            with wamsep.Steering(MODEL.blocks, Wrong()) as steering:
                MODEL.sample({k: v[:2] for k, v in BATCHES["noise"].items()}, steps=steering.steps(MODEL.timesteps))
        self.assertEqual(sum(len(m._forward_hooks) for m in MODEL.blocks), 0)


if __name__ == "__main__":
    unittest.main(verbosity=2)
