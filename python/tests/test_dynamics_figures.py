"""Fig. 6 on the small DiT, from the tool's outputs (notebooks/dynamics.ipynb): capture -> `basis` ->
the JVP maps of every clean input (wamsep.latent_jacobians) and Fig. 6a's linearity check ->
the dynamics file with the per-input maps /A_inputs -> `overlap` (the inputs' maps; and two tasks'
files compared in activation space with --bases) -> the notebook, executed headless, draws both
figures, which must exist and not be blank. Also `dynamics` (least squares) on the same dump, through
`lqr`. Prints the linearity and overlap tables (the figures the README quotes)."""
import os
import subprocess
import sys
import unittest

import h5py
import numpy as np

from wamsep_testing import SOURCE, WORK, capture_dit, require_torch, run_cli

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

MODEL = TinyDiT(seed=0)
K, TOP, INPUTS = 8, 3, 8
LAYERS = list(range(len(MODEL.blocks)))
DUMP, BASES = WORK / "dit.h5", WORK / "dit_basis.h5"


def dynamics_file(task, path):
    """The JVP maps of INPUTS clean episodes of `task` in its bases' coordinates, with Fig. 6a's check."""
    basis = wamsep.read_bases(BASES)
    T, L = len(MODEL.timesteps), len(LAYERS) - 1
    per_input = np.zeros((INPUTS, T, L, K, K))
    z_mean, cosine, ratio = np.zeros((T, L + 1, K)), np.zeros((T, L)), np.zeros((T, L))
    episode = episodes(MODEL, task, INPUTS, seed=3)
    for step, (c, hidden) in enumerate(MODEL.trajectory(episode)):
        V = [basis.get(perturbation="noise", task=f"task_{task}", layer=l, timestep=MODEL.timesteps[step]).V.astype(np.float64)
             for l in LAYERS]
        stage_map, states = MODEL.stage_map(c, LAYERS), [hidden[l] for l in LAYERS]
        A, z = wamsep.latent_jacobians(stage_map, states, V, MODEL.action_tokens)
        per_input[:, step], z_mean[step] = A, z.mean(0)
        cosine[step], ratio[step] = wamsep.linearity(stage_map, states, V, MODEL.action_tokens, A, scale=0.1, probes=4)
    wamsep.write_dynamics(path, layers=LAYERS, timesteps=MODEL.timesteps, A=per_input.mean(0), z_nominal=z_mean,
                          model="tiny-dit", perturbation="noise", task=f"task_{task}", source="jvp", inputs=INPUTS,
                          linearity=(cosine, ratio, 0.1), A_inputs=per_input)
    return per_input, cosine, ratio


class DynamicsFigures(unittest.TestCase):
    def test_pipeline_and_notebook(self):
        capture_dit(DUMP, MODEL, tasks=2, n=12, perturbations=("noise",))
        run_cli("basis", DUMP, "--perturbation", "noise", "-k", K, "-o", BASES)
        dynamics = {task: WORK / f"dynamics_task_{task}.h5" for task in (0, 1)}
        per_input, cosine, ratio = dynamics_file(0, dynamics[0])
        dynamics_file(1, dynamics[1])
        print(f"Fig. 6a on the small DiT ({INPUTS} clean inputs x 4 probes, |eps| = 0.1 |x|, k = {K}), mean over timesteps:")
        for l in range(len(LAYERS) - 1):
            print(f"  map {l}->{l + 1}: cosine {cosine[:, l].mean():.4f}, magnitude ratio {ratio[:, l].mean():.4f}")

        overlap = WORK / "overlap"
        out = run_cli("overlap", dynamics[0], "--top", TOP, "-o", overlap).stdout
        print(f"overlap of the {INPUTS} inputs' maps (task_0, top {TOP} of d_z = {K}):\n{out}")
        with h5py.File(f"{overlap}.h5", "r") as f:
            matrix, mean_off = f["overlap"][()], f["mean_off_diagonal"][()]
            self.assertEqual(matrix.shape, (len(MODEL.timesteps), len(LAYERS) - 1, INPUTS, INPUTS))
            self.assertEqual(f.attrs["chance"], TOP / K)
        # The same numbers from numpy: the per-input maps of the file, SVD, principal angles.
        W = np.linalg.svd(per_input[:, 0, 0])[2][:, :TOP].transpose(0, 2, 1)
        want = np.mean(np.linalg.svd(W[0].T @ W[1], compute_uv=False) ** 2)
        self.assertAlmostEqual(matrix[0, 0, 0, 1], want, places=10)
        self.assertTrue(np.all((mean_off > 0) & (mean_off <= 1)))

        tasks = WORK / "overlap_tasks"
        out = run_cli("overlap", dynamics[0], dynamics[1], "--top", TOP, "--bases", BASES, "-o", tasks).stdout
        print(f"overlap of task_0's and task_1's mean maps, in activation space (--bases):\n{out}")
        refused = run_cli("overlap", dynamics[0], dynamics[1], "--top", TOP, check=False)
        self.assertEqual(refused.returncode, 1, refused.stderr)
        self.assertIn("/ attribute 'task'", refused.stderr)

        # Least squares from the same dump, and lqr on it.
        fitted = WORK / "dit_least_squares.h5"
        out = run_cli("dynamics", DUMP, BASES, "--perturbations", "noise", "--tasks", "task_0", "-o", fitted).stdout
        print(f"dynamics (least squares over the dump's 12 contrast pairs of task_0):\n{out}")
        run_cli("lqr", BASES, fitted, "--setpoint", "nominal", "-o", WORK / "dit_least_squares_gains.h5")

        figures, state = WORK / "figures", WORK / "state"
        env = dict(os.environ, WAM_DYNAMICS=str(dynamics[0]), WAM_OVERLAP=f"{overlap}.h5", WAM_FIGURE_DIR=str(figures),
                   WAM_REPORT_DIR=str(WORK), MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1",
                   MPLCONFIGDIR=str(state / "matplotlib"), IPYTHONDIR=str(state / "ipython"),
                   JUPYTER_RUNTIME_DIR=str(state / "runtime"), JUPYTER_DATA_DIR=str(state / "data"),
                   JUPYTER_CONFIG_DIR=str(state / "config"))
        for name in ("dynamics_linearity.png", "dynamics_overlap.png"):
            (figures / name).unlink(missing_ok=True)
        executed = subprocess.run([sys.executable, "-m", "jupyter", "nbconvert", "--to", "notebook", "--execute",
                                   "--ExecutePreprocessor.timeout=120", "--output-dir", str(WORK), str(SOURCE / "notebooks/dynamics.ipynb")],
                                  env=env, capture_output=True, text=True, timeout=180)
        self.assertEqual(executed.returncode, 0, executed.stderr[-3000:])
        check = subprocess.run([sys.executable, str(SOURCE / "tests/reference/check_figures.py"), str(figures),
                                "dynamics_linearity.png", "dynamics_overlap.png"], capture_output=True, text=True)
        self.assertEqual(check.returncode, 0, check.stdout + check.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
