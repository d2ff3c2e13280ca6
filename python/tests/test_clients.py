"""Capture and steering on a policy whose sampler loop the test does not edit (user_policy.UserPolicy:
cross-attention, tuple outputs, keyword conditioning, 6 Euler steps on float timesteps, classifier-
free guidance as two separate calls per step): the clock driven by the denoiser's timestep argument
(ForwardTimesteps) and by a scheduler object (SchedulerTimesteps); both passes recorded, each equal
to hand-written hooks within 1e-6; the default records pass 0 without an error; steering of one
pass only; a Recorder and a Steering without clock= wiring and in either entry order (steered=True)."""
import unittest

import numpy as np

from wamsep_testing import require_torch

torch = require_torch()
import wamsep  # noqa: E402
from user_policy import UserPolicy  # noqa: E402

TOKENS = slice(1, 4)
B = 3


def inputs(seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(B, 6, generator=g), torch.tensor([0, 1, 2]), torch.randn(B, 5, 4, generator=g)


def hand_written(policy, observation, task, noise):
    """Every block call's pooled output, in call order: [steps, passes, L, B, D] float64."""
    calls = []
    handles = [block.register_forward_hook(lambda m, i, o: calls.append(o[0][:, TOKENS].mean(1).double()))
               for block in policy.blocks]
    try:
        policy.select_action(observation, task, noise)
    finally:
        for h in handles:
            h.remove()
    L = len(policy.blocks)
    stacked = torch.stack(calls).reshape(policy.steps, 2, L, B, -1)
    return stacked.numpy()


def recorded(sink, side="pos"):
    return sink.arrays("clean", "task", side).astype(np.float64)  # [B, L, T, D]


class Clients(unittest.TestCase):
    def check_passes(self, policy, driver):
        observation, task, noise = inputs()
        reference = hand_written(policy, observation, task, noise)
        cond, uncond = wamsep.MemorySink(), wamsep.MemorySink()
        with driver, wamsep.Recorder(policy.blocks, timesteps=policy.schedule, tokens=TOKENS,
                                     passes={0: cond, 1: uncond}) as recorder:
            with recorder.sample("pos", "task", "clean"):
                policy.select_action(observation, task, noise)
            with recorder.sample("neg", "task", "clean"):  # a second sampler call: the same steps again
                policy.select_action(observation, task, noise)
        for p, sink in enumerate((cond, uncond)):
            for side in ("pos", "neg"):
                values = recorded(sink, side).transpose(2, 1, 0, 3)  # [T, L, B, D]
                delta = np.abs(values - reference[:, p]).max()
                self.assertLessEqual(delta, 1e-6, (p, side))
        self.assertGreater(np.abs(reference[:, 0] - reference[:, 1]).max(), 1e-3)  # the passes differ
        self.assertIsNone(wamsep.shared_clock().current)

    def test_clock_from_the_denoisers_timestep_argument(self):
        policy = UserPolicy()
        self.check_passes(policy, wamsep.ForwardTimesteps(policy, "timestep"))
        self.assertNotIn("forward", vars(policy))  # restored
        # A position, or a function of (args, kwargs), instead of the name.
        self.check_passes(policy, wamsep.ForwardTimesteps(policy, 1))
        self.check_passes(policy, wamsep.ForwardTimesteps(policy, lambda args, kwargs: args[1]))
        with self.assertRaisesRegex(ValueError, "UserPolicy.forward has no parameter 't'"):
            wamsep.ForwardTimesteps(policy, "t")

    def test_clock_from_a_scheduler(self):
        policy = UserPolicy(use_scheduler=True)
        self.check_passes(policy, wamsep.SchedulerTimesteps(policy.scheduler))
        self.assertNotIn("step", vars(policy.scheduler))
        self.assertIsNone(wamsep.shared_clock().current)

    def test_default_records_the_first_pass(self):
        policy = UserPolicy()
        observation, task, noise = inputs()
        reference = hand_written(policy, observation, task, noise)
        with wamsep.ForwardTimesteps(policy, "timestep"), \
             wamsep.Recorder(policy.blocks, timesteps=policy.schedule, tokens=TOKENS) as recorder:
            with recorder.sample("pos", "task", "clean"):
                policy.select_action(observation, task, noise)  # CFG: two calls per step, no error
        values = recorded(recorder.sink).transpose(2, 1, 0, 3)
        self.assertLessEqual(np.abs(values - reference[:, 0]).max(), 1e-6)
        # A dump that keeps a subset of the steps.
        with wamsep.ForwardTimesteps(policy, "timestep"), \
             wamsep.Recorder(policy.blocks, timesteps=policy.schedule[::2], tokens=TOKENS, passes=1) as recorder:
            with recorder.sample("pos", "task", "clean"):
                policy.select_action(observation, task, noise)
        values = recorded(recorder.sink).transpose(2, 1, 0, 3)
        self.assertLessEqual(np.abs(values - reference[::2, 1]).max(), 1e-6)

    def test_steering_one_pass_without_clock_wiring(self):
        policy = UserPolicy()
        observation, task, noise = inputs()
        D = policy.dim
        vector = np.linspace(-1, 1, D)
        actadd = wamsep.ActAdd({(2, policy.schedule[0]): vector})  # layer 2 at the first step only
        plain, steered = wamsep.MemorySink(), wamsep.MemorySink()
        for sink, controller in ((plain, []), (steered, actadd)):
            # The Recorder entered first, steered=True: it records the steered outputs all the same.
            with wamsep.ForwardTimesteps(policy, "timestep"), \
                 wamsep.Recorder(policy.blocks, tokens=TOKENS, timesteps=policy.schedule, steered=True,
                                 passes={0: sink, 1: wamsep.MemorySink()}) as recorder, \
                 wamsep.Steering(policy.blocks, controller, tokens=TOKENS, passes=[0]) as steering:
                self.assertIs(steering.clock, recorder.clock)
                with recorder.sample("pos", "task", "clean") as block:
                    policy.select_action(observation, task, noise)
                sink.uncond = block.passes[1].sink
        before, after = recorded(plain), recorded(steered)
        moved = after[:, 2, 0] - before[:, 2, 0]
        self.assertLessEqual(np.abs(moved - vector[None]).max(), 1e-5)        # pass 0, layer 2, step 0: + vector
        self.assertEqual(np.abs(after[:, :2, 0] - before[:, :2, 0]).max(), 0)  # earlier layers: untouched
        self.assertEqual(np.abs(recorded(steered.uncond)[:, :, 0] - recorded(plain.uncond)[:, :, 0]).max(), 0)  # pass 1
        self.assertGreater(np.abs(recorded(steered.uncond)[:, :, 1] - recorded(plain.uncond)[:, :, 1]).max(), 0)  # x moved
        # steered=False: the outputs before the steering, whatever the entry order.
        sink = wamsep.MemorySink()
        with wamsep.ForwardTimesteps(policy, "timestep"), \
             wamsep.Steering(policy.blocks, actadd, tokens=TOKENS, passes=0), \
             wamsep.Recorder(policy.blocks, sink, tokens=TOKENS, timesteps=policy.schedule, steered=False) as recorder:
            with recorder.sample("pos", "task", "clean"):
                policy.select_action(observation, task, noise)
        unsteered = recorded(sink)
        self.assertEqual(np.abs(unsteered[:, 2, 0] - before[:, 2, 0]).max(), 0)
        self.assertEqual(np.abs(unsteered[:, 3, 0] - after[:, 3, 0]).max(), 0)  # the next block saw the steered input

    def test_jacobians_of_the_generic_stage_map(self):
        # float64, so that central differences resolve 1e-6; the trajectory of the policy's own sampler run.
        policy = UserPolicy().double()
        observation, task, noise = (x.double() if x.is_floating_point() else x for x in inputs())
        layers, k = [0, 1, 3], 3
        with wamsep.ForwardTimesteps(policy, "timestep"), wamsep.Trajectory(policy.blocks) as trajectory:
            policy.select_action(observation, task, noise)
        self.assertEqual(len(trajectory.timesteps), policy.steps)
        self.assertNotIn("forward", vars(policy.blocks[0]))
        rng = np.random.default_rng(0)
        V = [np.linalg.qr(rng.standard_normal((policy.dim, k)))[0] for _ in layers]
        for step in (0, 3):
            states, stage_map = trajectory.states(step, layers), trajectory.stage_map(step, layers)
            for l in range(len(layers) - 1):  # the map reproduces the run: the arguments are the run's
                with torch.no_grad():  # as the run was (MultiheadAttention's inference path rounds otherwise)
                    self.assertTrue(torch.equal(stage_map(l, states[l]), states[l + 1]))
            for spec in (TOKENS, np.array([1, 2, 3]), wamsep.TokenSelection(np.array([False, True, True, True, False]))):
                tokens = spec if isinstance(spec, wamsep.TokenSelection) else wamsep.TokenSelection(spec)
                A, z = wamsep.latent_jacobians(stage_map, states, V, tokens)
                h = 1e-5
                for l in range(len(layers) - 1):
                    for i in range(k):
                        shift = torch.as_tensor(V[l][:, i])
                        with torch.no_grad():
                            up = tokens.pool(stage_map(l, tokens.add(states[l], h * shift))).numpy() @ V[l + 1]
                            down = tokens.pool(stage_map(l, tokens.add(states[l], -h * shift))).numpy() @ V[l + 1]
                        delta = np.abs(A[:, l, :, i] - (up - down) / (2 * h)).max()
                        self.assertLessEqual(delta, 1e-6, (step, l, i))
                self.assertGreater(np.abs(A).max(), 0.05)
                cosine, ratio = wamsep.linearity(stage_map, states, V, tokens, A, scale=0.01, probes=2)
                self.assertGreater(cosine.min(), 0.99)

    def test_misuse(self):
        policy = UserPolicy()
        with self.assertRaisesRegex(ValueError, "passes: a dict of sinks per pass, and a sink"):
            wamsep.Recorder(policy.blocks, wamsep.MemorySink(), timesteps=[1.0], passes={0: wamsep.MemorySink()})
        with self.assertRaisesRegex(ValueError, "passes: expected 'all', a pass index"):
            wamsep.Steering(policy.blocks, [], passes=-1)
        observation, task, noise = inputs()
        with self.assertRaisesRegex(RuntimeError, "without activations of layer 0 at timestep 1"):
            with wamsep.ForwardTimesteps(policy, "timestep"), \
                 wamsep.Recorder(policy.blocks, timesteps=policy.schedule, passes={0: wamsep.MemorySink(),
                                                                                   2: wamsep.MemorySink()}) as recorder:
                with recorder.sample("pos", "task", "clean"):
                    policy.select_action(observation, task, noise)  # two passes per step, not three
        self.assertNotIn("forward", vars(policy))
        self.assertEqual(sum(len(b._forward_hooks) for b in policy.blocks), 0)


if __name__ == "__main__":
    unittest.main(verbosity=2)
