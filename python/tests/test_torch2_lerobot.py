"""A real robot policy from PyPI under torch 2.x (.venv-torch2): LeRobot's DiffusionPolicy with random
weights (a small config, no hub download), driven through its own select_action (observation queue,
action queue, a DDIM sampler call every n_action_steps calls), not edited. Its 1-D U-Net's blocks
return channels-first [B, C, T] outputs: the Recorder and the Steering take channels_first=True. The
clock is driven by the policy's diffusers scheduler (SchedulerTimesteps) and by the U-Net's `timestep`
argument (ForwardTimesteps). Checks: pooled mid-block outputs equal hand-written hooks (max |delta|
<= 1e-6) at every step; an ActAdd at one block and step moves that pooled output by its vector and
leaves the other block's output at that step before it alone; an episode of 12 select_action calls
(3 sampler calls) gives chunks 0, 1, 2 to a controller with no user code."""
import sys
import unittest

import numpy as np
import torch

import wamsep

assert int(torch.__version__.split(".")[0]) >= 2, f"expected torch 2.x here, got {torch.__version__}"


def _without_the_policies_index():
    """lerobot 0.4.4's lerobot/policies/__init__.py imports every policy, GR00T's among them, whose
    config class fails to build under transformers 5 (the version nnsight 0.8.1 brings into the same
    environment). The diffusion policy needs none of them: its package is loaded without that index."""
    import importlib.util
    import types

    spec = importlib.util.find_spec("lerobot")
    package = types.ModuleType("lerobot.policies")
    package.__path__ = [str(__import__("pathlib").Path(spec.origin).parent / "policies")]
    sys.modules.setdefault("lerobot.policies", package)


_without_the_policies_index()
from lerobot.configs.types import FeatureType, PolicyFeature  # noqa: E402
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig  # noqa: E402
from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy  # noqa: E402

B, STEPS, ACTION_STEPS = 2, 5, 4


def policy():
    torch.manual_seed(0)
    config = DiffusionConfig(
        input_features={"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(4,)),
                        "observation.environment_state": PolicyFeature(type=FeatureType.ENV, shape=(6,))},
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(2,))},
        horizon=8, n_obs_steps=2, n_action_steps=ACTION_STEPS, down_dims=(16, 32), kernel_size=3, n_groups=4,
        diffusion_step_embed_dim=16, num_train_timesteps=100, num_inference_steps=STEPS, noise_scheduler_type="DDIM",
        device="cpu")
    return DiffusionPolicy(config).eval()


def observation(i):
    g = torch.Generator().manual_seed(100 + i)
    return {"observation.state": torch.randn(B, 4, generator=g), "observation.environment_state": torch.randn(B, 6, generator=g)}


def act(p, calls, first=0):
    """calls select_action calls from a fresh episode, the sampler's noise seeded."""
    p.reset()
    torch.manual_seed(7)
    return [p.select_action(observation(first + i)) for i in range(calls)]


class LeRobot(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.policy = policy()
        cls.blocks = list(cls.policy.diffusion.unet.mid_modules)  # both [B, 32, T / 2]
        scheduler = cls.policy.diffusion.noise_scheduler
        scheduler.set_timesteps(STEPS)
        cls.timesteps = [float(t) for t in scheduler.timesteps]
        calls = []
        handles = [b.register_forward_hook(lambda m, i, o: calls.append(o.detach().double().mean(2))) for b in cls.blocks]
        cls.actions = act(cls.policy, ACTION_STEPS)  # one sampler call
        for h in handles:
            h.remove()
        cls.reference = torch.stack(calls).reshape(STEPS, len(cls.blocks), B, -1).numpy()  # [T, L, B, C]

    def capture(self, driver):
        with driver, wamsep.Recorder(self.blocks, timesteps=self.timesteps, channels_first=True) as recorder:
            with recorder.sample("pos", "task_0", "clean"):
                actions = act(self.policy, ACTION_STEPS)
        for a, b in zip(actions, self.actions):
            self.assertTrue(torch.equal(a, b))  # the hooks change nothing
        return recorder.sink.arrays("clean", "task_0", "pos").astype(np.float64).transpose(2, 1, 0, 3)

    def test_capture_driven_by_the_scheduler(self):
        captured = self.capture(wamsep.SchedulerTimesteps(self.policy.diffusion.noise_scheduler))
        delta = np.abs(captured - self.reference).max()
        print(f"LeRobot DiffusionPolicy: max |delta| against hand-written hooks {delta:.3g}")
        self.assertLessEqual(delta, 1e-6)

    def test_capture_driven_by_the_unets_timestep_argument(self):
        captured = self.capture(wamsep.ForwardTimesteps(self.policy.diffusion.unet, "timestep"))
        self.assertLessEqual(np.abs(captured - self.reference).max(), 1e-6)

    def test_steering_and_an_episode(self):
        C = self.reference.shape[-1]
        vector = np.linspace(-1, 1, C)
        actadd = wamsep.ActAdd({(0, self.timesteps[0]): vector})
        results = {}
        for name, controller in (("plain", []), ("steered", actadd)):
            with wamsep.SchedulerTimesteps(self.policy.diffusion.noise_scheduler), \
                 wamsep.Steering(self.blocks, controller, channels_first=True), \
                 wamsep.Recorder(self.blocks, timesteps=self.timesteps, channels_first=True) as recorder:
                with recorder.sample("pos", "task_0", "clean"):
                    results[name] = (act(self.policy, ACTION_STEPS), recorder.sink)
        before, after = (results[n][1].arrays("clean", "task_0", "pos").astype(np.float64) for n in ("plain", "steered"))
        self.assertLessEqual(np.abs(after[:, 0, 0] - before[:, 0, 0] - vector).max(), 1e-5)
        self.assertGreater(np.abs(after[:, 1, 0] - before[:, 1, 0]).max(), 1e-4)  # the next block saw it
        self.assertFalse(torch.equal(results["plain"][0][0], results["steered"][0][0]))  # so did the actions

        class Chunked(wamsep.Controller):
            def __init__(self):
                self.chunk, self.seen = 9, []

            def correction(self, context):
                self.seen.append(self.chunk)

        controller = Chunked()
        with wamsep.SchedulerTimesteps(self.policy.diffusion.noise_scheduler), \
             wamsep.Steering(self.blocks[:1], controller, channels_first=True) as steering:
            with steering.episode() as episode:
                act(self.policy, 3 * ACTION_STEPS)  # 12 select_action calls: 3 sampler calls
        self.assertEqual(episode.calls, 3)
        self.assertEqual(controller.seen, [0] * STEPS + [1] * STEPS + [2] * STEPS)


if __name__ == "__main__":
    print(f"torch {torch.__version__}, python {sys.version.split()[0]}")
    unittest.main(verbosity=2)
