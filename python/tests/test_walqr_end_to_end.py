"""WA-LQR end to end on the small DiT, for each of the tinydit's perturbations
at its default strength (noise: Gaussian image noise of std 1; camera: the crop shifted by 2
pixels; gripper: +1 on the proprio's gripper entry): capture (clean inputs as pos, the perturbed
ones as neg, the same seeds; one dump for the three) -> `wam-separability basis` -> the blocks'
latent Jacobians (wamsep.latent_jacobians on clean nominal inputs the basis did not see, one
trajectory for the three) -> write_dynamics -> `wam-separability lqr --setpoint nominal --lambda 0`
(beta* = the nominal inputs' mean feature strength v' z_nominal) -> steered sampling with
wamsep.WALQR, on held-out clean and perturbed inputs.

The feature-tracking error is alpha = beta*_L - v_L' V_L' pool(x_L) at the last block (the recorder's
pooled output after steering, per sample), |alpha| averaged over the samples and the 5 timesteps.
The intervention norm is the sum over the steered blocks (1 .. 5) and timesteps of |u| (u: the
vector added to each action token), averaged over the samples; ActAdd's is gamma sum |a|, the same
for every input. ActAdd's gamma is the one that gives it WA-LQR's tracking on the perturbed inputs
(bisection below its best gamma) where some gamma does; otherwise its best gamma (golden-section
search), where its tracking has a floor above WA-LQR's.

What it shows (figures printed; docs/python.md, "WA-LQR at run time", quotes them):
* Fig. 6a on the small DiT (linearity: cosine and magnitude ratio per block at |eps| = 0.1 |x|).
* (a), every perturbation: WA-LQR cuts the perturbed run's |alpha| at the last block by more than
  half, and the controller's own alpha equals the one measured from the recorded output; at later
  chunks (larger r(tau)) the gains shrink, so does |u|, and tracking gets worse.
* (b), per perturbation: WA-LQR's intervention on clean inputs against ActAdd's. A per-sample
  closed loop regulates the clean inputs' own spread around the setpoint as well as the
  perturbation's shift, while ActAdd removes the shift only, so the ratio follows the separation
  along v^z: the perturbed inputs' mean alpha against the clean inputs' std of alpha. At the
  default strengths the shift is within two clean stds (noise 0.86, camera 1.70, gripper 0.14),
  and the ratio is above the quarter of ActAdd's that the paper's claim (b) expects, for each (1.66,
  1.01; for gripper ActAdd's best gamma is about 0, the ratio unbounded). The claim itself is an
  expected failure (test_claim_b_at_most_a_quarter_of_actadds, each miss with its reason in
  MISS_REASON): a change which makes it hold shows as an unexpected success, which fails the run,
  and has to update docs/python.md and this note.
The pipeline runs once, in setUpClass; the tests only read its figures, in any order.
"""
import math
import time
import unittest

import numpy as np

from wamsep_testing import WORK, capture_dit, require_torch, run_cli

torch = require_torch()
# The model's tensors are tiny: one intra-op thread. Two spin against ctest -j2's other test on the
# 2 cores (this test took 77 s in the full suite, 14 s with one thread under the same load).
torch.set_num_threads(1)
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

START = time.time()
MODEL = TinyDiT(seed=0)
PERTURBATIONS = ("noise", "camera", "gripper")
# Why the intervention claim (b) (WA-LQR's sum |u| on clean inputs at most a quarter of ActAdd's) misses,
# per perturbation (measured; docs/python.md, "WA-LQR at run time").
MISS_REASON = {
    "noise": "Gaussian image noise moves the last block along v^z by about one clean std of alpha",
    "camera": "the shifted crop moves the last block along v^z by 1.3 to 1.7 clean stds of alpha",
    "gripper": "the gripper offset barely moves the action tokens' last block along v^z (0.2 to 0.3 clean stds "
               "on the held-out pairs, less than the setpoint's sampling error: ActAdd's best gamma is about 0)",
}
CAPTURE_SEED, NOMINAL_SEED, HELD_OUT_SEED = 1, 3, 5   # the basis' episodes, the Jacobians', the steered ones
K, CHUNKS, N, SCALE = 4, 3, 12, 0.1
DUMP, BASES = WORK / "dump.h5", WORK / "bases.h5"
LAYERS = list(range(len(MODEL.blocks)))
STEERED = LAYERS[1:]           # stage 0 (block 0) is measured only: its control is added at block 1
TOKENS = MODEL.action_tokens
T, L = len(MODEL.timesteps), len(LAYERS) - 1

BASIS_COMMAND = ["basis", DUMP, "-k", str(K), "-o", BASES]


class Experiment:
    """What the perturbations share: capture -> basis (every perturbation of the dump), and the nominal
    trajectory (clean inputs the basis did not see) for their Jacobians, and the held-out clean inputs."""

    def __init__(self):
        capture_dit(DUMP, MODEL, tasks=1, n=N, perturbations=PERTURBATIONS, seed=CAPTURE_SEED)
        run_cli(*BASIS_COMMAND)
        self.bases = wamsep.read_bases(BASES)
        self.nominal = episodes(MODEL, 0, N, seed=NOMINAL_SEED)
        self.trajectory = [(MODEL.stage_map(c, LAYERS), [hidden[l] for l in LAYERS])
                           for c, hidden in MODEL.trajectory(self.nominal)]
        self.clean = episodes(MODEL, 0, N, seed=HELD_OUT_SEED)

    def basis(self, perturbation, layer, timestep):
        return self.bases.get(perturbation=perturbation, task="task_0", layer=layer, timestep=timestep)


def lqr_gains(ex, perturbation):
    """Jacobians and Fig. 6a's check on the nominal trajectory in this perturbation's bases, the
    dynamics file, `lqr` (defaults: q = 1, q_terminal = 1, r(tau) = exp(tau)): (gains, cosine, ratio)."""
    A_mean, z_mean = np.zeros((T, L, K, K)), np.zeros((T, L + 1, K))
    cosine, ratio = np.zeros((T, L)), np.zeros((T, L))
    for step, (stage_map, states) in enumerate(ex.trajectory):
        V = [ex.basis(perturbation, l, MODEL.timesteps[step]).V.astype(np.float64) for l in LAYERS]
        A, z = wamsep.latent_jacobians(stage_map, states, V, TOKENS)
        A_mean[step], z_mean[step] = A.mean(0), z.mean(0)
        cosine[step], ratio[step] = wamsep.linearity(stage_map, states, V, TOKENS, A, scale=SCALE, probes=4)
    dynamics, gains = WORK / f"{perturbation}_dynamics.h5", WORK / f"{perturbation}_gains.h5"
    wamsep.write_dynamics(dynamics, layers=LAYERS, timesteps=MODEL.timesteps, A=A_mean, z_nominal=z_mean, model="tiny-dit",
                          perturbation=perturbation, task="task_0", source="jvp", inputs=N,
                          linearity=(cosine, ratio, SCALE))
    run_cli("lqr", BASES, dynamics, "--setpoint", "nominal", "--lambda", "0", "--chunks", str(CHUNKS), "-o", gains)
    return wamsep.read_gains(gains), cosine, ratio


def golden_minimum(f, low, high, iterations=16):
    """The minimiser of a unimodal f on [low, high] (golden-section search): (x, f(x))."""
    ratio = (math.sqrt(5) - 1) / 2
    a, b = low, high
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = f(d)
    return (c, fc) if fc < fd else (d, fd)


def crossing(f, target, low, high, iterations=20):
    """The x in [low, high] where a decreasing f reaches target (bisection; f(low) > target >= f(high))."""
    for _ in range(iterations):
        middle = (low + high) / 2
        low, high = (middle, high) if f(middle) > target else (low, middle)
    return high


class Perturbation:
    """The pipeline's figures for one perturbation (all |alpha| at the last block, means over samples and timesteps)."""

    def __init__(self, ex, name):
        self.ex, self.name = ex, name
        self.gains, self.cosine, self.ratio = lqr_gains(ex, name)
        self.inputs = {"clean": ex.clean, "perturbed": episodes(MODEL, 0, N, seed=HELD_OUT_SEED, perturbation=name),
                       "nominal": ex.nominal}
        self.last = [(ex.basis(name, LAYERS[-1], t).V.astype(np.float64), self.gains.vz[s, -1], self.gains.beta_target[s, -1])
                     for s, t in enumerate(MODEL.timesteps)]
        self.unsteered = {side: self.run([], side) for side in ("clean", "perturbed")}
        self.walqr = {side: self.run_walqr(side) for side in ("clean", "perturbed")}   # (alpha, sum |u|, controller)
        self.chunks = [self.walqr["perturbed"][:2]] + [self.run_walqr("perturbed", tau)[:2] for tau in range(1, CHUNKS)]
        self.target = float(np.abs(self.walqr["perturbed"][0]).mean())
        self.actadd_unit = sum(np.linalg.norm(ex.basis(name, l, t).actadd) for l in STEERED for t in MODEL.timesteps)
        self.best_gamma, self.floor = golden_minimum(self.actadd_tracking, 0.0, 0.5)
        self.matched = self.floor <= self.target
        self.gamma = crossing(self.actadd_tracking, self.target, 0.0, self.best_gamma) if self.matched else self.best_gamma
        self.actadd_tracking_at_gamma = self.actadd_tracking(self.gamma)
        self.actadd_norm = self.gamma * self.actadd_unit
        self.intervention_ratio = self.walqr["clean"][1] / self.actadd_norm
        # The separation along v^z (means over the timesteps): the perturbed inputs' mean alpha (the
        # error an open-loop shift can remove) against the clean inputs' std of alpha (the spread it
        # cannot); the pairs' shift (perturbed minus clean, the same episodes) and the clean inputs'
        # mean alpha (the setpoint's offset from these held-out inputs) beside them.
        self.shift = float(np.abs(self.unsteered["perturbed"].mean(0)).mean())
        self.clean_std = float(self.unsteered["clean"].std(0).mean())
        self.paired_shift = float(np.abs((self.unsteered["perturbed"] - self.unsteered["clean"]).mean(0)).mean())
        self.clean_offset = float(np.abs(self.unsteered["clean"].mean(0)).mean())

    def error(self, side, steered=False):
        return float(np.abs(self.walqr[side][0] if steered else self.unsteered[side]).mean())

    def run(self, controller, side):
        """alpha at the last block [N, T] of a steered sampler run (the recorder sees the steered outputs)."""
        sink = wamsep.MemorySink()
        with wamsep.Steering(MODEL.blocks, controller, tokens=TOKENS) as steering, \
             wamsep.Recorder(MODEL.blocks, sink, timesteps=MODEL.timesteps, tokens=TOKENS, clock=steering.clock) as recorder:
            steering.rollout()
            with recorder.sample("neg", "task_0", "run"):
                MODEL.sample(self.inputs[side], steps=recorder.steps(MODEL.timesteps))
        x = sink.arrays("run", "task_0", "neg").astype(np.float64)[:, -1]          # [N, T, D]
        return np.stack([beta - x[:, s] @ V @ v for s, (V, v, beta) in enumerate(self.last)], axis=1)

    def run_walqr(self, side, chunk=0):
        """(alpha [N, T] at the last block, mean intervention norm, the controller)."""
        controller = wamsep.WALQR(self.ex.bases, self.gains, chunk=chunk, record=True)
        alpha = self.run(controller, side)
        return alpha, float(np.mean(sum(entry[4] for entry in controller.log))), controller

    def actadd_tracking(self, gamma):
        controller = wamsep.ActAdd.from_bases(self.ex.bases, perturbation=self.name, task="task_0", layers=STEERED, gamma=gamma)
        return float(np.abs(self.run(controller, "perturbed")).mean())


class EndToEnd(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        experiment = Experiment()
        cls.measured = {name: Perturbation(experiment, name) for name in PERTURBATIONS}

    def test_linearity_fig_6a(self):
        for name, m in self.measured.items():
            print(f"Fig. 6a on the small DiT, {name}'s bases ({N} clean nominal inputs x 4 probes, k = {K}, "
                  f"|eps| = {SCALE} |x|), mean over the 5 timesteps (min over them):")
            for l in range(L):
                print(f"  block {LAYERS[l]}->{LAYERS[l + 1]}: cosine {m.cosine[:, l].mean():.4f} ({m.cosine[:, l].min():.4f}), "
                      f"magnitude ratio {m.ratio[:, l].mean():.4f} ({m.ratio[:, l].min():.4f} .. {m.ratio[:, l].max():.4f})")
            with self.subTest(perturbation=name):
                self.assertGreater(m.cosine.min(), 0.999)
                self.assertLess(np.abs(m.ratio - 1).max(), 0.01)

    def test_walqr_halves_the_tracking_error(self):
        for name, m in self.measured.items():
            alpha, norm, controller = m.walqr["perturbed"]
            before, after = m.error("perturbed"), m.error("perturbed", steered=True)
            print(f"(a) {name}: perturbed |alpha| at block {LAYERS[-1]}: unsteered {before:.4f} -> WA-LQR {after:.4f} "
                  f"(x {after / before:.3f}); per timestep {np.abs(m.unsteered['perturbed']).mean(0).round(3)} -> "
                  f"{np.abs(alpha).mean(0).round(3)}; sum |u| {norm:.3f}")
            print(f"    per chunk tau (r = " + ", ".join(f"{r:.3g}" for r in m.gains.r) + "): |alpha| "
                  + ", ".join(f"{np.abs(a).mean():.4f}" for a, _ in m.chunks) + "; sum |u| "
                  + ", ".join(f"{n:.3f}" for _, n in m.chunks))
            with self.subTest(perturbation=name):
                self.assertLess(after, 0.5 * before)
                # The controller's own alpha at the last stage is the one measured from the recorded output.
                logged = np.stack([e[3] for e in controller.log if e[2] == LAYERS[-1]], axis=1)
                np.testing.assert_allclose(logged, alpha, rtol=0, atol=1e-4 * np.abs(alpha).max())
                # The chunk schedule: r(tau) grows with tau, the gains shrink, so do |u| and the tracking.
                for (a0, n0), (a1, n1) in zip(m.chunks, m.chunks[1:]):
                    self.assertLess(n1, n0)
                    self.assertGreater(np.abs(a1).mean(), np.abs(a0).mean())

    def test_intervention_on_clean_inputs(self):
        for name, m in self.measured.items():
            how = (f"the gamma {m.gamma:.4f} that gives it WA-LQR's {m.target:.4f} (|alpha| {m.actadd_tracking_at_gamma:.4f})"
                   if m.matched else f"its best gamma {m.gamma:.4f}: a floor {m.floor:.4f} above WA-LQR's {m.target:.4f}")
            ratio = f"{m.intervention_ratio:.3f}" if m.actadd_norm > 1e-3 else "unbounded (ActAdd's best gamma is 0)"
            print(f"(b) {name}: ActAdd's best |alpha| on the perturbed inputs {m.floor:.4f} at gamma {m.best_gamma:.4f}; "
                  f"compared at {how}")
            print(f"    sum |u| on clean inputs: WA-LQR {m.walqr['clean'][1]:.3f} (clean |alpha| {m.error('clean'):.4f} -> "
                  f"{m.error('clean', steered=True):.4f}) vs ActAdd {m.actadd_norm:.3f}: ratio {ratio} (claim (b) expects <= 0.25)")
            print(f"    clean |alpha| {m.error('clean'):.4f} = {m.error('clean') / m.error('perturbed'):.2f} x the perturbed "
                  f"{m.error('perturbed'):.4f}; along v^z: perturbed mean alpha {m.shift:.4f} vs clean std {m.clean_std:.4f} "
                  f"({m.shift / m.clean_std:.2f} clean stds; the pairs' shift {m.paired_shift:.4f}, the clean inputs' mean "
                  f"alpha {m.clean_offset:.4f})")
            nominal = self.nominal(m)
            with self.subTest(perturbation=name):
                self.assertLess(m.best_gamma, 0.45)                   # not the search interval's upper end
                self.assertLess(m.error("clean", steered=True), 0.5 * m.error("clean"))
                self.assertGreater(m.floor, 1.5 * m.target)          # no gamma gives ActAdd WA-LQR's tracking
                # Why claim (b) misses (test_claim_b_at_most_a_quarter_of_actadds): the shift along v^z is
                # within a few clean stds, so the clean spread is a large part of the perturbed error,
                # ActAdd removes the shift only and WA-LQR regulates the spread as well.
                self.assertLess(m.shift, 2.5 * m.clean_std)           # measured 0.86, 1.70, 0.14 clean stds
                if name == "noise":
                    self.assertGreater(m.error("clean"), 0.5 * m.error("perturbed"))   # measured 0.71
                if name == "gripper":
                    self.assertLess(m.paired_shift, 0.5 * m.clean_std)                  # measured 0.20
                else:
                    self.assertGreater(m.best_gamma, 0.05)
                # beta* is the nominal inputs' mean strength: their mean alpha is 0, their spread steered as much.
                self.assertLess(nominal, 1e-4)

    @unittest.expectedFailure
    def test_claim_b_at_most_a_quarter_of_actadds(self):
        """The paper's claim (b): on clean inputs WA-LQR's sum |u| is at most a quarter of ActAdd's. A known
        miss at the default strengths (MISS_REASON); an unexpected success fails the run."""
        misses = {name: f"ratio {m.intervention_ratio:.3f}: {MISS_REASON[name]}"
                  for name, m in self.measured.items() if not m.intervention_ratio <= 0.25}
        self.assertEqual(misses, {})

    @staticmethod
    def nominal(m):
        """The nominal inputs' largest |mean alpha| over the timesteps; prints WA-LQR's sum |u| on them."""
        alpha = m.run([], "nominal")
        _, norm, _ = m.run_walqr("nominal")
        print(f"    on the nominal inputs themselves (mean alpha {np.abs(alpha.mean(0)).max():.1e}, |alpha| "
              f"{np.abs(alpha).mean():.4f}): WA-LQR's sum |u| {norm:.3f}")
        return float(np.abs(alpha.mean(0)).max())

    @classmethod
    def tearDownClass(cls):
        print(f"commands: wam-separability {' '.join(str(a) if not hasattr(a, 'name') else a.name for a in BASIS_COMMAND)}; "
              f"per perturbation P: wam-separability lqr {BASES.name} P_dynamics.h5 --setpoint nominal --lambda 0 "
              f"--chunks {CHUNKS} -o P_gains.h5")
        print(f"total {time.time() - START:.1f} s")


if __name__ == "__main__":
    unittest.main(verbosity=2)
