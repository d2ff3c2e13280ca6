"""The examples in the package's docstrings run as written (doctest), so that a wrong example fails
the suite: every module of wamsep whose docstrings hold examples, in a scratch folder that holds the
files they read (noise.h5: a TinyDiT dump of 2 tasks x 8 pairs, its `basis -k 4` output noise_basis.h5,
and gains.h5, the `lqr` gains over random dynamics on it). Each main entry point (ENTRY_POINTS) must
have an example of its own: a docstring without one fails too."""
import doctest
import importlib
import os
import unittest

import numpy as np

from wamsep_testing import WORK, capture_dit, require_torch, run_cli

require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT  # noqa: E402

MODULES = ["timesteps", "capture", "dump_writer", "bases", "steering", "gains", "dynamics", "trajectory", "episodes",
           "reach", "gating", "sequential", "analysis"]
ENTRY_POINTS = ["Recorder", "MemorySink", "DumpWriter", "read_bases", "Steering", "ActAdd", "SubspaceActAdd", "WALQR",
                "Gated", "Gate", "action_reach", "sequential_vectors", "ForwardTimesteps", "SchedulerTimesteps",
                "Trajectory", "trajectory.Trajectory.stage_map", "latent_jacobians", "separability", "sweep", "pairwise",
                "basis", "basis_sweep", "benjamini_hochberg", "steering.Steering.episode"]


ANALYSIS = ["separability", "sweep", "pairwise", "basis", "basis_sweep", "benjamini_hochberg"]
if not wamsep.extension_available():  # the compiled functions' examples need wamsep._core (WAM_BUILD_PYTHON)
    MODULES.remove("analysis")
    ENTRY_POINTS = [name for name in ENTRY_POINTS if name not in ANALYSIS]


def fixtures():
    """The files the examples read, made once in WORK (the examples' working folder)."""
    model = TinyDiT(seed=0)
    dump, bases = WORK / "noise.h5", WORK / "noise_basis.h5"
    if not dump.exists():
        capture_dit(dump, model, tasks=2, n=8, perturbations=("noise",), rows=False)
    if not bases.exists():
        run_cli("basis", dump, "--perturbation", "noise", "-k", "4", "-o", bases)
    gains = WORK / "gains.h5"
    if not gains.exists():
        rng = np.random.default_rng(0)
        T, L = len(model.timesteps), len(model.blocks) - 1
        A = rng.standard_normal((T, L, 4, 4))
        A *= 0.9 / np.abs(np.linalg.eigvals(A)).max(axis=-1)[..., None, None]
        wamsep.write_dynamics(WORK / "dynamics.h5", layers=range(L + 1), timesteps=model.timesteps, A=A,
                              z_nominal=rng.standard_normal((T, L + 1, 4)), model="tiny-dit", perturbation="noise",
                              task="task_0", source="doctest")
        run_cli("lqr", bases, WORK / "dynamics.h5", "--setpoint", "nominal", "--chunks", "3", "-o", gains)


def examples_of(name):
    """The doctest examples of one entry point's own docstring ("Name" in wamsep, or "module.Class.method")."""
    if "." in name:
        module, *path = name.split(".")
        obj = importlib.import_module(f"wamsep.{module}")
        for part in path:
            obj = getattr(obj, part)
    else:
        obj = getattr(wamsep, name)
    doc = obj.__doc__ or ""
    return doctest.DocTestParser().get_examples(doc, name)


class Doctests(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        fixtures()
        cls.previous = os.getcwd()
        os.chdir(WORK)

    @classmethod
    def tearDownClass(cls):
        os.chdir(cls.previous)

    def test_every_entry_point_has_an_example(self):
        missing = [name for name in ENTRY_POINTS if not examples_of(name)]
        self.assertEqual(missing, [], "entry points whose docstring has no example")

    def test_the_examples_run_as_written(self):
        attempted = 0
        for name in MODULES:
            module = importlib.import_module(f"wamsep.{name}")
            with self.subTest(module=name):
                result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                                         report=True)
                self.assertEqual(result.failed, 0, f"wamsep.{name}: {result.failed} of {result.attempted} examples failed")
                attempted += result.attempted
        self.assertGreater(attempted, len(ENTRY_POINTS))


if __name__ == "__main__":
    unittest.main(verbosity=2)
