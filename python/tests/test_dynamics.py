"""WA-LQR's latent dynamics from the small DiT (wamsep.dynamics, docs/dynamics-format.md):
the JVP maps A~ = V_{l+1}' pool(J spread(V_l)) equal central finite differences of the same blocks
in float64; Fig. 6a's linearity check (cosine and magnitude ratio of the true latent response to
random eps, |eps| = scale |x|, against A~ eps) tends to 1 as the scale shrinks; the dynamics file
written from them goes through `lqr` with a nominal-relative setpoint. Prints the linearity table
(the figures the README quotes)."""
import copy
import unittest

import h5py
import numpy as np

from wamsep_testing import WORK, capture_dit, require_torch, run_cli

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

MODEL = TinyDiT(seed=0)
DUMP, BASES, DYNAMICS, GAINS = WORK / "noise.h5", WORK / "noise_basis.h5", WORK / "dynamics.h5", WORK / "gains.h5"
K = 4
capture_dit(DUMP, MODEL, tasks=1, n=12, perturbations=("noise",))
run_cli("basis", DUMP, "--perturbation", "noise", "-k", str(K), "-o", BASES)
BASIS_FILE = wamsep.read_bases(BASES)
LAYERS = list(range(len(MODEL.blocks)))
CLEAN = episodes(MODEL, 0, 6, seed=3)  # nominal inputs: clean episodes the basis did not see
TOKENS = MODEL.action_tokens


def bases_at(timestep):
    return [BASIS_FILE.get(perturbation="noise", task="task_0", layer=l, timestep=timestep).V.astype(np.float64) for l in LAYERS]


def dynamics_at(model, step, episode=CLEAN):
    c, hidden = model.trajectory(episode)[step]
    return model.stage_map(c, LAYERS), [hidden[l] for l in LAYERS]


class LatentDynamics(unittest.TestCase):
    def test_jvp_maps_equal_finite_differences(self):
        model = copy.deepcopy(MODEL).double()
        episode = {key: value.double() if value.is_floating_point() else value for key, value in CLEAN.items()}
        step = 2
        stage_map, states = dynamics_at(model, step, episode)
        V = bases_at(model.timesteps[step])
        A, z = wamsep.latent_jacobians(stage_map, states, V, TOKENS)
        self.assertEqual(A.shape, (6, len(LAYERS) - 1, K, K))
        h = 1e-5
        for l in range(len(LAYERS) - 1):
            x = states[l]
            for i in range(K):
                shift = torch.zeros_like(x)
                shift[:, TOKENS, :] = torch.as_tensor(V[l][:, i])
                with torch.no_grad():
                    plus, minus = stage_map(l, x + h * shift), stage_map(l, x - h * shift)
                column = ((plus - minus)[:, TOKENS, :].mean(1) / (2 * h)).numpy() @ V[l + 1]
                error = np.abs(A[:, l, :, i] - column).max() / np.abs(column).max()
                self.assertLess(error, 1e-6, (l, i))
        # z: the nominal states in the bases' coordinates.
        self.assertTrue(np.allclose(z[:, 0], states[0][:, TOKENS, :].mean(1).numpy() @ V[0]))

    def test_linearity_and_lqr_on_the_dynamics_file(self):
        T, L = len(MODEL.timesteps), len(LAYERS) - 1
        A_mean, z_mean = np.zeros((T, L, K, K)), np.zeros((T, L + 1, K))
        scales = (0.01, 0.1, 0.3)
        cosine, ratio = np.zeros((len(scales), T, L)), np.zeros((len(scales), T, L))
        for step, timestep in enumerate(MODEL.timesteps):
            stage_map, states = dynamics_at(MODEL, step)
            V = bases_at(timestep)
            A, z = wamsep.latent_jacobians(stage_map, states, V, TOKENS)
            A_mean[step], z_mean[step] = A.mean(0), z.mean(0)
            for s, scale in enumerate(scales):
                cosine[s, step], ratio[s, step] = wamsep.linearity(stage_map, states, V, TOKENS, A, scale=scale, probes=4)
        print("Fig. 6a on the small DiT (6 clean inputs x 4 probes, k = 4): mean over timesteps per block l -> l+1")
        print("scale  " + "  ".join(f"{l}->{l + 1}: cos / ratio" for l in range(L)))
        for s, scale in enumerate(scales):
            print(f"{scale:<5}  " + "  ".join(f"{cosine[s, :, l].mean():.4f} / {ratio[s, :, l].mean():.4f}" for l in range(L)))
        # Differentiable blocks: the linear prediction is exact to first order.
        self.assertGreater(cosine[0].min(), 0.999)
        self.assertLess(np.abs(ratio[0] - 1).max(), 0.01)
        # The error grows with the probe's size.
        self.assertLessEqual(np.abs(1 - cosine[0]).mean(), np.abs(1 - cosine[2]).mean())

        wamsep.write_dynamics(DYNAMICS, layers=LAYERS, timesteps=MODEL.timesteps, A=A_mean, z_nominal=z_mean,
                              model="tiny-dit", perturbation="noise", task="task_0", source="jvp", inputs=6,
                              linearity=(cosine[1], ratio[1], scales[1]))
        out = run_cli("lqr", BASES, DYNAMICS, "--setpoint", "nominal", "--lambda", "0", "--chunks", "3", "-o", GAINS).stdout
        self.assertIn("rho(A~ - B~K)", out)
        with h5py.File(GAINS, "r") as f:
            self.assertEqual(f["K"].shape, (T, 3, L, K, K))
            # lambda = 0 with a nominal setpoint: beta* is the nominal inputs' own feature strength.
            self.assertTrue(np.allclose(f["beta_target"][()], np.einsum("tlk,tlk->tl", f["vz"][()], z_mean)))
        with h5py.File(DYNAMICS, "r") as f:
            self.assertEqual(f.attrs["format"], b"wam-separability dynamics")  # fixed-length: in the checksummed header
            self.assertEqual(f["A"].shape, (T, L, K, K))


if __name__ == "__main__":
    unittest.main(verbosity=2)
