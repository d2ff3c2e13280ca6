"""wamsep.WALQR, the runtime of `wam-separability lqr`'s gains, on the small DiT: the correction
added at stage l + 1 is V_{l+1} K_{l,t,tau} alpha_l v_l with alpha_l = beta*_l - v_l' V_l' pool(x_l)
measured on stage l's steered output (a recorder hooked before the steering sees each block's
unsteered output, one hooked after it the steered one: their difference is the correction), for
consecutive and for sparse stage layers, at several chunks; read_gains and the mismatch checks
(another basis' k, perturbation, model, v^z, basis path; an incomplete or foreign file; a missing
timestep, chunk or stage; a forward pass outside a timestep).

Tolerance: the pooled values are float32 means of R = 4 tokens (|error| <= (R + 1) u max|h| each,
u = 2^-24), the correction is rounded to float32 once per token: 8 (R + 2) u max|h| bounds both
sides' differences with room to spare."""
import shutil
import unittest

import h5py
import numpy as np

from wamsep_testing import WORK, capture_dit, require_torch, run_cli

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

U = 2.0 ** -24
MODEL = TinyDiT(seed=0)
TOKENS = MODEL.action_tokens
R = MODEL.chunk
DUMP, BASES, BASES3 = WORK / "noise.h5", WORK / "noise_basis.h5", WORK / "noise_basis_k3.h5"
capture_dit(DUMP, MODEL, tasks=1, n=8, perturbations=("noise",))
run_cli("basis", DUMP, "--perturbation", "noise", "-k", "4", "-o", BASES)
run_cli("basis", DUMP, "--perturbation", "noise", "-k", "3", "-o", BASES3)
BASIS_FILE = wamsep.read_bases(BASES)
INPUTS = episodes(MODEL, 0, 5, seed=5, perturbation="noise")


def gains_file(name, layers, timesteps, chunks=3):
    """lqr's gains on random dynamics (spectral radius 0.9 and 1.2 alternating) for these stages."""
    rng = np.random.default_rng(len(layers) * 10 + len(timesteps))
    T, L = len(timesteps), len(layers) - 1
    A = rng.standard_normal((T, L, 4, 4))
    for t in range(T):
        for l in range(L):
            A[t, l] *= (0.9 if l % 2 else 1.2) / np.abs(np.linalg.eigvals(A[t, l])).max()
    dynamics, gains = WORK / f"{name}_dynamics.h5", WORK / f"{name}.h5"
    wamsep.write_dynamics(dynamics, layers=layers, timesteps=timesteps, A=A, z_nominal=rng.standard_normal((T, L + 1, 4)),
                          model="tiny-dit", perturbation="noise", task="task_0", source="test")
    run_cli("lqr", BASES, dynamics, "--setpoint", "nominal", "--lambda", "0.5", "--chunks", str(chunks), "--r-init", "0.5",
            "--q-feature", "2", "-o", gains)
    return gains


ALL = gains_file("gains_all", list(range(6)), MODEL.timesteps)
SPARSE = gains_file("gains_sparse", [1, 3, 5], MODEL.timesteps)
TWO_STEPS = gains_file("gains_two_steps", list(range(6)), [999.0, 500.0])


def run(controller, tokens=TOKENS, steps=None):
    """Pooled block outputs before and after the steering, [N, L, T, D] float64 each."""
    before, after = wamsep.MemorySink(), wamsep.MemorySink()
    with wamsep.Recorder(MODEL.blocks, before, timesteps=MODEL.timesteps, tokens=tokens) as pre, \
         wamsep.Steering(MODEL.blocks, controller, tokens=tokens, clock=pre.clock) as steering, \
         wamsep.Recorder(MODEL.blocks, after, timesteps=MODEL.timesteps, tokens=tokens, clock=pre.clock) as post:
        steering.rollout()
        with pre.sample("neg", "task_0", "x"), post.sample("neg", "task_0", "x"):
            MODEL.sample(INPUTS, steps=pre.steps(MODEL.timesteps if steps is None else steps))
    return (sink.arrays("x", "task_0", "neg").astype(np.float64) for sink in (before, after))


class WALQR(unittest.TestCase):
    def check_law(self, path, chunk, tokens=TOKENS):
        gains = wamsep.read_gains(path)
        controller = wamsep.WALQR.from_files(BASES, path, chunk=chunk, record=True)
        before, after = run(controller, tokens)
        tol = 8 * (R + 2) * U * max(np.abs(before).max(), np.abs(after).max())
        stages = [int(x) for x in gains.layers]
        steered = 0
        for s, t in enumerate(MODEL.timesteps):
            i = list(gains.timesteps).index(t)
            for block in range(len(MODEL.blocks)):
                shift = after[:, block, s] - before[:, block, s]
                if block not in stages[1:]:
                    np.testing.assert_array_equal(shift, 0, f"block {block} is not a steered stage of {path.name}")
                    continue
                l = stages.index(block)
                V_prev = BASIS_FILE.get(perturbation="noise", task="task_0", layer=stages[l - 1], timestep=t).V.astype(np.float64)
                V = BASIS_FILE.get(perturbation="noise", task="task_0", layer=block, timestep=t).V.astype(np.float64)
                alpha = gains.beta_target[i, l - 1] - after[:, stages[l - 1], s] @ V_prev @ gains.vz[i, l - 1]
                expected = alpha[:, None] * (V @ (gains.K[i, chunk, l - 1] @ gains.vz[i, l - 1]))[None, :]
                scale = np.abs(expected).max()
                self.assertGreater(scale, 1e-3)  # a correction worth checking
                self.assertLessEqual(np.abs(shift - expected).max(), tol + 1e-6 * scale, (path.name, chunk, t, block))
                steered += 1
        self.assertEqual(steered, len(MODEL.timesteps) * (len(stages) - 1))
        # The log: every stage of every step; |u| is the norm of the correction added.
        self.assertEqual(len(controller.log), len(MODEL.timesteps) * len(stages))
        for chunk_logged, t, block, alpha, norm in controller.log:
            self.assertEqual(chunk_logged, chunk)
            s = MODEL.timesteps.index(t)
            np.testing.assert_allclose(norm, np.linalg.norm(after[:, block, s] - before[:, block, s], axis=1), atol=4 * tol)

    def test_the_control_law(self):
        for chunk in (0, 2):
            self.check_law(ALL, chunk)
        # Sparse stages: blocks 3 and 5 steered from stages 1 and 3, blocks 0, 1, 2, 4 untouched;
        # the selection as integer positions.
        self.check_law(SPARSE, 1, tokens=np.arange(TOKENS.start, TOKENS.stop))

    def test_chunks_and_gain_schedule(self):
        gains = wamsep.read_gains(ALL)
        self.assertEqual((gains.chunks, gains.dz, gains.setpoint, gains.control), (3, 4, "nominal", "subspace"))
        self.assertTrue(np.all(np.diff(gains.r) > 0))
        controller = wamsep.WALQR(BASIS_FILE, gains)
        self.assertEqual(controller.chunk, 0)
        controller.next_chunk()
        controller.next_chunk()
        self.assertEqual(controller.chunk, 2)
        with self.assertRaisesRegex(KeyError, r"no gains for action chunk 3: the file holds chunks 0 \.\. 2"):
            controller.next_chunk()
        for bad in (-1, 1.5, True):
            with self.assertRaisesRegex(KeyError, "no gains for action chunk"):
                controller.chunk = bad
        with self.assertRaisesRegex(KeyError, "action chunk 5"):
            wamsep.WALQR(BASIS_FILE, gains, chunk=5)

    def test_timesteps_stages_and_clock(self):
        # A sampler step the gains do not cover: an error, or (strict=False) left alone.
        with self.assertRaisesRegex(KeyError, r"no gains at timestep 749: the file holds \[999.0, 500.0\]"):
            run(wamsep.WALQR(BASIS_FILE, TWO_STEPS))
        before, after = run(wamsep.WALQR(BASIS_FILE, TWO_STEPS, strict=False))
        for s, t in enumerate(MODEL.timesteps):
            moved = np.abs(after[:, :, s] - before[:, :, s]).max()
            self.assertGreater(moved, 0) if t in (999.0, 500.0) else self.assertEqual(moved, 0, t)
        # Hooks that miss a stage of the gains file.
        with self.assertRaisesRegex(RuntimeError, r"stage 0 \(layer 0\) was not measured before it .* hook every layer"):
            with wamsep.Steering(MODEL.blocks[1:], wamsep.WALQR(BASIS_FILE, ALL), layers=range(1, 6), tokens=TOKENS) as s:
                MODEL.sample(INPUTS, steps=s.steps(MODEL.timesteps))
        with self.assertRaisesRegex(RuntimeError, "outside any timestep"):
            with wamsep.Steering(MODEL.blocks, wamsep.WALQR(BASIS_FILE, ALL), tokens=TOKENS):
                MODEL.sample(INPUTS)
        self.assertEqual(sum(len(m._forward_hooks) for m in MODEL.blocks), 0)

    def test_an_episode_of_sampler_calls_advances_tau(self):
        # Three sampler calls of the model's own loop (TinyDiT.sample, not edited), the clock driven by its
        # timestep argument: the episode sets tau = 0, 1, 2 per call, and resets the per-pass state.
        controller = wamsep.WALQR.from_files(BASES, ALL, record=True)
        controller.chunk = 2  # left from an earlier episode: the episode starts at 0
        with wamsep.ForwardTimesteps(MODEL, "t"), wamsep.Steering(MODEL.blocks, controller, tokens=TOKENS) as steering:
            with steering.episode() as episode:
                outputs = [MODEL.sample(INPUTS) for _ in range(3)]
            self.assertEqual(episode.calls, 3)
        passes = len(MODEL.timesteps) * 6  # log entries per sampler call: 5 timesteps x 6 stages
        self.assertEqual([entry[0] for entry in controller.log], [0] * passes + [1] * passes + [2] * passes)
        self.assertEqual([entry[1] for entry in controller.log[:passes:6]], MODEL.timesteps)
        # Each call steered with its chunk's gains: the same as setting controller.chunk by hand.
        for tau in range(3):
            by_hand = wamsep.WALQR.from_files(BASES, ALL, chunk=tau)
            with wamsep.Steering(MODEL.blocks, by_hand, tokens=TOKENS) as s:
                self.assertTrue(torch.equal(MODEL.sample(INPUTS, steps=s.steps(MODEL.timesteps)), outputs[tau]))
        # A fourth call past lqr --chunks 3: a KeyError saying so.
        with wamsep.ForwardTimesteps(MODEL, "t"), wamsep.Steering(MODEL.blocks, controller, tokens=TOKENS) as steering:
            with self.assertRaisesRegex(KeyError, r"sampler call 4 needs chunk 3: make the gains with `lqr --chunks`"):
                with steering.episode():
                    for _ in range(4):
                        MODEL.sample(INPUTS)

    def test_gains_that_do_not_match_the_basis(self):
        with self.assertRaisesRegex(ValueError, r"does not match .*noise_basis_k3\.h5: d_z = 4 in the gains, k = 3"):
            wamsep.WALQR.from_files(BASES3, ALL)

        def altered(name, change):
            path = WORK / f"altered_{name}.h5"
            shutil.copyfile(ALL, path)
            with h5py.File(path, "r+") as f:
                change(f)
            return path

        def attribute(key, value):
            def change(f):
                f.attrs[key] = value
            return change

        def vz(f):
            f["vz"][0, 2] = -f["vz"][0, 2]

        def basis_path(f):
            paths = f["basis_path"][()]
            paths[1] = paths[0]
            del f["basis_path"]
            f["basis_path"] = paths

        cases = [("perturbation", attribute("perturbation", "camera"), ValueError,
                  r"does not match .*: the gains' stage layer 0, timestep 999 \(perturbation 'camera'.*no basis with"),
                 ("model", attribute("model", "other-dit"), ValueError, r"the gains are for model 'other-dit'"),
                 ("vz", vz, ValueError, r"v\^z of the basis at layer 2, timestep 999 .* differs from the gains' /vz"),
                 ("basis_path", basis_path, ValueError, r"the gains' basis at layer 1, timestep 999 .* is /bases/"),
                 ("control", attribute("control", "dynamics"), ValueError, r"lqr --control dynamics.*subspace"),
                 ("format", attribute("format", "wam-separability dynamics"), ValueError, "not an output of `wam-separability lqr`"),
                 ("complete", lambda f: f.attrs.__delitem__("complete"), ValueError, "not a complete gains output")]
        for name, change, error, message in cases:
            with self.subTest(name):
                with self.assertRaisesRegex(error, message):
                    wamsep.WALQR.from_files(BASES, altered(name, change))


if __name__ == "__main__":
    unittest.main(verbosity=2)
