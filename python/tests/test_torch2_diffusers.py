"""A real client from PyPI under torch 2.x (.venv-torch2, run by torch2_runner.py): diffusers'
DiTTransformer2DModel with random weights (a small config, no hub download) inside diffusers' own
DiTPipeline loop with a DDIMScheduler, neither edited. The clock is driven by the scheduler
(SchedulerTimesteps) and, in a second run, by the transformer's `timestep` argument
(ForwardTimesteps). The pipeline's classifier-free guidance is one batched call per step ([cond;
uncond], 2B samples): the Recorder labels the halves per sample (task "cond" / "uncond"). Checks:
the pooled block outputs equal hand-written hooks (max |delta| <= 1e-6) for both halves at every
block and step; an ActAdd at one block and step moves that pooled output by exactly its vector
(float32 rounding) and leaves the earlier blocks alone; WA-LQR-style episodes: three pipeline calls
in one steering.episode() give chunks 0, 1, 2 to a controller; the JVP maps of the generic stage map
(wamsep.Trajectory) on the DiT's blocks equal central differences within 1e-6 in float64."""
import sys
import unittest

import numpy as np
import torch

import wamsep

assert int(torch.__version__.split(".")[0]) >= 2, f"expected torch 2.x here, got {torch.__version__}"
from diffusers import AutoencoderKL, DDIMScheduler, DiTPipeline, DiTTransformer2DModel  # noqa: E402

STEPS, B = 4, 2


def pipeline():
    torch.manual_seed(0)
    transformer = DiTTransformer2DModel(num_attention_heads=2, attention_head_dim=8, in_channels=4, out_channels=8,
                                        num_layers=3, sample_size=8, patch_size=2, num_embeds_ada_norm=1000)
    with torch.no_grad():  # adaLN-Zero starts at zero: random gates, so that the blocks do something
        for block in transformer.transformer_blocks:
            block.norm1.linear.weight.normal_(0, 0.3)
    vae = AutoencoderKL(in_channels=3, out_channels=3, down_block_types=("DownEncoderBlock2D",),
                        up_block_types=("UpDecoderBlock2D",), block_out_channels=(8,), latent_channels=4,
                        norm_num_groups=8, sample_size=8)
    pipe = DiTPipeline(transformer=transformer.eval(), vae=vae.eval(), scheduler=DDIMScheduler(num_train_timesteps=1000))
    pipe.set_progress_bar_config(disable=True)
    return pipe


def schedule(pipe):
    copy = DDIMScheduler.from_config(pipe.scheduler.config)
    copy.set_timesteps(STEPS)
    return [float(t) for t in copy.timesteps]


def run(pipe, seed=0):
    return pipe(class_labels=[3, 7], num_inference_steps=STEPS, generator=torch.Generator().manual_seed(seed),
                output_type="np").images


LABELS = ["cond"] * B + ["uncond"] * B  # the pipeline's batch: [class labels; the null class]


class Diffusers(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.pipe = pipeline()
        cls.blocks = cls.pipe.transformer.transformer_blocks
        cls.timesteps = schedule(cls.pipe)
        calls = []
        handles = [b.register_forward_hook(lambda m, i, o: calls.append(o.detach().double().mean(1))) for b in cls.blocks]
        run(cls.pipe)
        for h in handles:
            h.remove()
        cls.reference = torch.stack(calls).reshape(STEPS, len(cls.blocks), 2 * B, -1).numpy()  # [T, L, 2B, D]

    def capture(self, driver):
        sink = wamsep.MemorySink()
        with driver, wamsep.Recorder(self.blocks, sink, timesteps=self.timesteps) as recorder:
            with recorder.sample("pos", LABELS, "dit"):
                run(self.pipe)
        return {half: sink.arrays("dit", half, "pos").astype(np.float64).transpose(2, 1, 0, 3) for half in ("cond", "uncond")}

    def check(self, captured):
        for h, half in enumerate(("cond", "uncond")):
            delta = np.abs(captured[half] - self.reference[:, :, h * B:(h + 1) * B]).max()
            print(f"diffusers DiT, {half}: max |delta| against hand-written hooks {delta:.3g}")
            self.assertLessEqual(delta, 1e-6, half)
        self.assertGreater(np.abs(captured["cond"] - captured["uncond"]).max(), 1e-4)

    def test_capture_driven_by_the_scheduler(self):
        self.check(self.capture(wamsep.SchedulerTimesteps(self.pipe.scheduler)))
        self.assertNotIn("step", vars(self.pipe.scheduler))

    def test_capture_driven_by_the_transformers_timestep_argument(self):
        self.check(self.capture(wamsep.ForwardTimesteps(self.pipe.transformer, "timestep")))

    def test_steering_and_episodes(self):
        D = self.reference.shape[-1]
        vector = np.linspace(-0.5, 0.5, D)
        actadd = wamsep.ActAdd({(1, self.timesteps[0]): vector})
        results = {}
        for name, controller in (("plain", []), ("steered", actadd)):
            sink = wamsep.MemorySink()
            with wamsep.SchedulerTimesteps(self.pipe.scheduler), \
                 wamsep.Recorder(self.blocks, sink, timesteps=self.timesteps, steered=True) as recorder, \
                 wamsep.Steering(self.blocks, controller):
                with recorder.sample("pos", LABELS, "dit"):
                    run(self.pipe)
            results[name] = np.concatenate([sink.arrays("dit", h, "pos") for h in ("cond", "uncond")]).astype(np.float64)
        moved = results["steered"][:, 1, 0] - results["plain"][:, 1, 0]
        self.assertLessEqual(np.abs(moved - vector).max(), 1e-5)
        self.assertEqual(np.abs(results["steered"][:, 0] [:, 0] - results["plain"][:, 0][:, 0]).max(), 0)

        class Chunked(wamsep.Controller):
            def __init__(self):
                self.chunk, self.seen = 5, []

            def correction(self, context):
                self.seen.append(self.chunk)

        controller = Chunked()
        with wamsep.SchedulerTimesteps(self.pipe.scheduler), wamsep.Steering(self.blocks[:1], controller) as steering:
            with steering.episode() as episode:
                for seed in range(3):
                    run(self.pipe, seed)
        self.assertEqual(episode.calls, 3)
        self.assertEqual(controller.seen, [0] * STEPS + [1] * STEPS + [2] * STEPS)

    def test_jacobians_of_the_dit_blocks(self):
        pipe = pipeline()
        pipe.transformer.double()
        blocks = pipe.transformer.transformer_blocks
        # The pipeline makes float32 latents from the transformer's dtype: float64 here, end to end.
        with wamsep.ForwardTimesteps(pipe.transformer, "timestep"), wamsep.Trajectory(blocks) as trajectory:
            with torch.no_grad():
                latents = torch.randn(2 * B, 4, 8, 8, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
                pipe.transformer(latents, timestep=torch.full((2 * B,), 500.0, dtype=torch.float64),
                                 class_labels=torch.tensor([3, 7, 1000, 1000]))
        layers, k = [0, 2], 3
        rng = np.random.default_rng(0)
        V = [np.linalg.qr(rng.standard_normal((16, k)))[0] for _ in layers]
        tokens = wamsep.TokenSelection(slice(2, 12))
        states, stage_map = trajectory.states(0, layers), trajectory.stage_map(0, layers)
        A, _ = wamsep.latent_jacobians(stage_map, states, V, tokens)
        h = 1e-5
        for i in range(k):
            shift = torch.as_tensor(V[0][:, i])
            with torch.no_grad():
                up = tokens.pool(stage_map(0, tokens.add(states[0], h * shift))).numpy() @ V[1]
                down = tokens.pool(stage_map(0, tokens.add(states[0], -h * shift))).numpy() @ V[1]
            delta = np.abs(A[:, 0, :, i] - (up - down) / (2 * h)).max()
            self.assertLessEqual(delta, 1e-6, i)
        self.assertGreater(np.abs(A).max(), 0.05)


if __name__ == "__main__":
    print(f"torch {torch.__version__}, python {sys.version.split()[0]}")
    unittest.main(verbosity=2)
