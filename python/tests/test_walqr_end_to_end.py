"""WA-LQR end to end on the small DiT (issue 17's must-show): capture (clean inputs as pos, Gaussian
image noise as neg, the same seeds) -> `wam-separability basis` -> the blocks' latent Jacobians
(wamsep.latent_jacobians on clean nominal inputs the basis did not see) -> write_dynamics ->
`wam-separability lqr --setpoint nominal --lambda 0` (beta* = the nominal inputs' mean feature
strength v' z_nominal) -> steered sampling with wamsep.WALQR, on held-out clean and perturbed inputs.

The feature-tracking error is alpha = beta*_L - v_L' V_L' pool(x_L) at the last block (the recorder's
pooled output after steering, per sample), |alpha| averaged over the samples and the 5 timesteps.
The intervention norm is the sum over the steered blocks (1 .. 5) and timesteps of |u| (u: the
vector added to each action token), averaged over the samples; ActAdd's is gamma sum |a|, the same
for every input.

What it shows (figures printed; README.md quotes them):
* Fig. 6a on the small DiT (linearity: cosine and magnitude ratio per block at |eps| = 0.1 |x|).
* (a) WA-LQR cuts the perturbed run's |alpha| at the last block by more than half (to ~0.33 of
  unsteered), and the controller's own alpha equals the one measured from the recorded output.
* The chunk schedule: at later chunks (larger r(tau)) the gains shrink, so does |u|, and tracking
  gets worse.
* (b), measured: ActAdd's tracking on the perturbed inputs has a floor (the gamma minimising it,
  found by golden-section search, is still ~2.2x WA-LQR's |alpha|): an open-loop shift moves every
  sample alike and cannot remove the samples' spread, so no gamma gives ActAdd WA-LQR's tracking.
  At ActAdd's best gamma, WA-LQR's intervention on clean inputs is NOT at most a quarter of
  ActAdd's (issue 17's expectation): it is larger than ActAdd's, because the clean inputs are not
  individually near the setpoint: their feature strength spreads around its mean by a |alpha| of
  ~0.8 against the perturbed run's ~1.1, and a per-sample closed loop regulates that spread too
  (on the nominal inputs themselves, whose mean alpha is 0 by construction, just as much).
  The test pins that (ratio > 1/4, clean spread > half the perturbed error) so that a change which
  makes the claim hold has to update README.md and this note.
"""
import math
import time
import unittest

import numpy as np

from wamsep_testing import WORK, capture_dit, require_torch, run_cli

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

START = time.time()
MODEL = TinyDiT(seed=0)
K, CHUNKS = 4, 3
DUMP, BASES, DYNAMICS, GAINS = (WORK / name for name in ("noise.h5", "noise_basis.h5", "dynamics.h5", "gains.h5"))
LAYERS = list(range(len(MODEL.blocks)))
STEERED = LAYERS[1:]           # stage 0 (block 0) is measured only: its control is added at block 1
TOKENS = MODEL.action_tokens
T, L = len(MODEL.timesteps), len(LAYERS) - 1

# capture -> basis
capture_dit(DUMP, MODEL, tasks=1, n=12, perturbations=("noise",))
run_cli("basis", DUMP, "--perturbation", "noise", "-k", str(K), "-o", BASES)
BASIS_FILE = wamsep.read_bases(BASES)


def basis(layer, timestep):
    return BASIS_FILE.get(perturbation="noise", task="task_0", layer=layer, timestep=timestep)


# Jacobians on nominal clean inputs (seed 3: not the basis' episodes), and Fig. 6a's check
NOMINAL = episodes(MODEL, 0, 12, seed=3)
A_MEAN, Z_MEAN = np.zeros((T, L, K, K)), np.zeros((T, L + 1, K))
COSINE, RATIO, SCALE = np.zeros((T, L)), np.zeros((T, L)), 0.1
for step, (c, hidden) in enumerate(MODEL.trajectory(NOMINAL)):
    stage_map, states = MODEL.stage_map(c, LAYERS), [hidden[l] for l in LAYERS]
    V = [basis(l, MODEL.timesteps[step]).V.astype(np.float64) for l in LAYERS]
    A, z = wamsep.latent_jacobians(stage_map, states, V, TOKENS)
    A_MEAN[step], Z_MEAN[step] = A.mean(0), z.mean(0)
    COSINE[step], RATIO[step] = wamsep.linearity(stage_map, states, V, TOKENS, A, scale=SCALE, probes=4)
wamsep.write_dynamics(DYNAMICS, layers=LAYERS, timesteps=MODEL.timesteps, A=A_MEAN, z_nominal=Z_MEAN, model="tiny-dit",
                      perturbation="noise", task="task_0", source="jvp", inputs=12, linearity=(COSINE, RATIO, SCALE))

# lqr (defaults: q = 1, q_terminal = 1, r(tau) = exp(tau))
LQR_COMMAND = ["lqr", BASES, DYNAMICS, "--setpoint", "nominal", "--lambda", "0", "--chunks", str(CHUNKS), "-o", GAINS]
run_cli(*LQR_COMMAND)
GAINS_FILE = wamsep.read_gains(GAINS)

# held-out inputs: clean and perturbed pairs (seed 5)
INPUTS = {"clean": episodes(MODEL, 0, 12, seed=5), "noise": episodes(MODEL, 0, 12, seed=5, perturbation="noise"),
          "nominal": NOMINAL}
LAST = [(basis(LAYERS[-1], t).V.astype(np.float64), GAINS_FILE.vz[s, -1], GAINS_FILE.beta_target[s, -1])
        for s, t in enumerate(MODEL.timesteps)]


def run(controller, inputs):
    """alpha at the last block [N, T] of a steered sampler run (the recorder sees the steered outputs)."""
    sink = wamsep.MemorySink()
    with wamsep.Steering(MODEL.blocks, controller, tokens=TOKENS) as steering, \
         wamsep.Recorder(MODEL.blocks, sink, timesteps=MODEL.timesteps, tokens=TOKENS, clock=steering.clock) as recorder:
        steering.rollout()
        with recorder.sample("neg", "task_0", "run"):
            MODEL.sample(INPUTS[inputs], steps=recorder.steps(MODEL.timesteps))
    x = sink.arrays("run", "task_0", "neg").astype(np.float64)[:, -1]          # [N, T, D]
    return np.stack([beta - x[:, s] @ V @ v for s, (V, v, beta) in enumerate(LAST)], axis=1)


def walqr(inputs, chunk=0):
    """(alpha [N, T] at the last block, mean intervention norm, the controller)."""
    controller = wamsep.WALQR(BASIS_FILE, GAINS_FILE, chunk=chunk, record=True)
    alpha = run(controller, inputs)
    return alpha, float(np.mean(sum(entry[4] for entry in controller.log))), controller


ACTADD_NORM = sum(np.linalg.norm(basis(l, t).actadd) for l in STEERED for t in MODEL.timesteps)  # sum |a|


def actadd_tracking(gamma):
    controller = wamsep.ActAdd.from_bases(BASIS_FILE, perturbation="noise", task="task_0", layers=STEERED, gamma=gamma)
    return float(np.abs(run(controller, "noise")).mean())


def golden_minimum(f, low, high, iterations=24):
    """The minimiser of a unimodal f on [low, high] (golden-section search)."""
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


class EndToEnd(unittest.TestCase):
    def test_1_linearity_fig_6a(self):
        print(f"Fig. 6a on the small DiT (12 clean nominal inputs x 4 probes, k = {K}, |eps| = {SCALE} |x|), "
              "mean over the 5 timesteps (min over them):")
        for l in range(L):
            print(f"  block {LAYERS[l]}->{LAYERS[l + 1]}: cosine {COSINE[:, l].mean():.4f} ({COSINE[:, l].min():.4f}), "
                  f"magnitude ratio {RATIO[:, l].mean():.4f} ({RATIO[:, l].min():.4f} .. {RATIO[:, l].max():.4f})")
        self.assertGreater(COSINE.min(), 0.999)
        self.assertLess(np.abs(RATIO - 1).max(), 0.01)

    def test_2_walqr_halves_the_tracking_error(self):
        unsteered = np.abs(run([], "noise"))
        alpha, norm, controller = walqr("noise")
        before, after = unsteered.mean(), np.abs(alpha).mean()
        print(f"(a) perturbed |alpha| at block {LAYERS[-1]}: unsteered {before:.4f} -> WA-LQR {after:.4f} "
              f"(x {after / before:.3f}); per timestep {unsteered.mean(0).round(3)} -> {np.abs(alpha).mean(0).round(3)}; "
              f"sum |u| {norm:.3f}")
        self.assertLess(after, 0.5 * before)
        self.assertLess(after, 0.4 * before)  # measured 0.33: a margin below the one half
        # The controller's own alpha at the last stage is the one measured from the recorded output.
        logged = np.stack([e[3] for e in controller.log if e[2] == LAYERS[-1]], axis=1)
        np.testing.assert_allclose(logged, alpha, rtol=0, atol=1e-4 * np.abs(alpha).max())
        # The chunk schedule: r(tau) grows with tau, the gains shrink, so do |u| and the tracking.
        figures = [(after, norm)] + [(float(np.abs(a).mean()), n) for a, n, _ in (walqr("noise", tau) for tau in range(1, CHUNKS))]
        print("    per chunk tau (r = " + ", ".join(f"{r:.3g}" for r in GAINS_FILE.r) + "): |alpha| "
              + ", ".join(f"{a:.4f}" for a, _ in figures) + "; sum |u| " + ", ".join(f"{n:.3f}" for _, n in figures))
        for (a0, n0), (a1, n1) in zip(figures, figures[1:]):
            self.assertLess(n1, n0)
            self.assertGreater(a1, a0)

    def test_3_intervention_on_clean_inputs(self):
        walqr_noise, _, _ = walqr("noise")
        target = float(np.abs(walqr_noise).mean())
        gamma, floor = golden_minimum(actadd_tracking, 0.0, 0.5)
        clean_unsteered = float(np.abs(run([], "clean")).mean())
        noise_unsteered = float(np.abs(run([], "noise")).mean())
        clean_alpha, clean_norm, _ = walqr("clean")
        actadd_norm = gamma * ACTADD_NORM
        print(f"(b) ActAdd on the perturbed inputs: best |alpha| {floor:.4f} at gamma {gamma:.4f} (golden-section "
              f"search on [0, 0.5]); WA-LQR's {target:.4f}: no gamma gives ActAdd WA-LQR's tracking")
        print(f"    intervention norm on clean inputs: WA-LQR {clean_norm:.3f} (|alpha| {clean_unsteered:.4f} -> "
              f"{np.abs(clean_alpha).mean():.4f}) vs ActAdd at gamma {gamma:.4f}: {actadd_norm:.3f}; "
              f"ratio {clean_norm / actadd_norm:.3f} (issue 17 expected <= 0.25)")
        print(f"    why: the clean inputs' own |alpha| at the last block is {clean_unsteered:.4f}, the perturbed run's "
              f"{noise_unsteered:.4f}: the clean inputs spread around the setpoint and the closed loop regulates each")
        # The nominal inputs themselves: beta* is their mean feature strength, so their mean alpha is 0 at
        # every timestep, and still the closed loop steers each of them by about as much.
        nominal_alpha = run([], "nominal")
        _, nominal_norm, _ = walqr("nominal")
        print(f"    on the nominal inputs themselves (mean alpha {np.abs(nominal_alpha.mean(0)).max():.1e}, spread: |alpha| "
              f"{np.abs(nominal_alpha).mean():.4f}): WA-LQR's sum |u| {nominal_norm:.3f}, ratio {nominal_norm / actadd_norm:.3f}")
        self.assertLess(np.abs(nominal_alpha.mean(0)).max(), 1e-4)
        self.assertGreater(nominal_norm / actadd_norm, 0.25)
        self.assertGreater(floor, 1.5 * target)              # measured 2.2: ActAdd cannot match WA-LQR's tracking
        self.assertGreater(clean_norm / actadd_norm, 0.25)   # measured 1.66: the 1/4 is not met (see above)
        self.assertGreater(clean_unsteered, 0.5 * noise_unsteered)
        self.assertLess(np.abs(clean_alpha).mean(), 0.5 * clean_unsteered)

    @classmethod
    def tearDownClass(cls):
        print(f"commands: wam-separability basis {DUMP.name} --perturbation noise -k {K} -o {BASES.name}; "
              f"wam-separability {' '.join(str(a) if not hasattr(a, 'name') else a.name for a in LQR_COMMAND)}")
        print(f"total {time.time() - START:.1f} s")


if __name__ == "__main__":
    unittest.main(verbosity=2)
