"""Bad input and bad options raise the right Python exception with the library's one-line message:
ValueError for a bad argument or option value (the CLI's exit 2), wamsep.InputError (an OSError)
for a bad input file (exit 1), TypeError for a keyword that does not exist or a value of the wrong
type. Also: the defaults are the CLI's, and the GIL is released while the library computes.
Environment: WAM_SOURCE_DIR, WAM_TEST_DIR; the module on PYTHONPATH.
"""
import os
import threading
import time
import unittest
from pathlib import Path

import h5py
import numpy as np

import wamsep

EXAMPLE = Path(os.environ["WAM_SOURCE_DIR"]) / "data" / "example.h5"
WORK = Path(os.environ["WAM_TEST_DIR"])
WORK.mkdir(parents=True, exist_ok=True)

rng = np.random.default_rng(0)
POS = (rng.normal(size=(12, 16)) + 1).astype(np.float32)
NEG = rng.normal(size=(12, 16)).astype(np.float32)


class Errors(unittest.TestCase):
    def raises(self, exception, pattern, function, *args, **kwargs):
        with self.assertRaisesRegex(exception, pattern) as caught:
            function(*args, **kwargs)
        self.assertNotIn("\n", str(caught.exception))  # one line
        return caught.exception

    def test_dtypes_and_shapes(self):
        self.raises(ValueError, r"^pos: expected float16 or float32 values .*got float64", wamsep.separability, POS.astype(np.float64), NEG)
        self.raises(ValueError, r"^neg: expected float16 or float32 values .*got int32", wamsep.separability, POS, NEG.astype(np.int32))
        self.raises(ValueError, r"^pos: expected float16 or float32 .*>f4", wamsep.separability, POS.astype(">f4"), NEG)
        self.raises(ValueError, r"^pos: expected a 2-D array \(samples x D\), got shape \(16,\)", wamsep.separability, POS[0], NEG)
        self.raises(ValueError, r"^pos: no samples", wamsep.separability, POS[:0], NEG)
        self.raises(ValueError, r"^neg: width D = 8 differs from D = 16 of pos", wamsep.separability, POS, NEG[:, :8])
        self.raises(ValueError, r"^pos: expected an array, got None", wamsep.separability, None, NEG)
        # Other layouts and float16 are accepted: a transposed view, every other row.
        wamsep.separability(np.asfortranarray(POS), NEG[::1], permutations=0)
        wamsep.separability(POS[::2].astype(np.float16), NEG[::2].astype(np.float16), permutations=0)

    def test_pairs(self):
        self.raises(ValueError, r"^pairs: expected integer pairs of shape \(P, 2\) with P >= 1, found float64 \(2, 2\)",
                    wamsep.separability, POS, NEG, np.zeros((2, 2)))
        self.raises(ValueError, r"^pairs: expected integer pairs of shape \(P, 2\)", wamsep.separability, POS, NEG, np.zeros((2, 3), int))
        self.raises(ValueError, r"^pairs: expected integer pairs of shape \(P, 2\) with P >= 1", wamsep.separability, POS, NEG,
                    np.zeros((0, 2), int))
        self.raises(ValueError, r"^pairs: pair 1 = \(12, 0\) is out of range: pos index must be < N\+ = 12", wamsep.separability,
                    POS, NEG, np.array([[0, 0], [12, 0]]))
        self.raises(ValueError, r"^pairs: pair 0 = \(0, -1\) is out of range", wamsep.separability, POS, NEG, np.array([[0, -1]]))
        self.raises(ValueError, r"^cv: 1 pair to use; the held-out loss needs at least 2", wamsep.separability, POS, NEG,
                    np.array([[0, 0]]), cv=2)

    def test_non_finite_values(self):
        bad = POS.copy()
        bad[3, 5] = np.nan
        self.raises(ValueError, r"^pos: non-finite value \(NaN\) at sample 3, column 5; expected finite activations",
                    wamsep.separability, bad, NEG)
        bad = NEG.copy()
        bad[7, 0] = np.inf
        self.raises(ValueError, r"^neg: non-finite value \(Inf\) at sample 7, column 0", wamsep.separability, POS, bad)
        self.raises(ValueError, r"^rows: non-finite value \(Inf\) at sample 7", wamsep.basis, bad, k=2)

    def test_option_values(self):
        for options, pattern in [
            (dict(C=0), r"^C: expected a number in \(0, 1e\+15\]"),
            (dict(C=float("nan")), r"^C: expected a number in \(0, 1e\+15\]"),
            (dict(C=1e16), r"^C: expected a number in \(0, 1e\+15\]"),
            (dict(components=0), r"^components: expected 1 to 16, got 0"),
            (dict(components=17), r"^components: expected 1 to 16, got 17"),
            (dict(components=2**40), r"^components: 1099511627776 is out of range"),
            (dict(scale="foo"), r"'foo' is not a scaling; expected rms \(default\), standardize or none"),
            (dict(svm_tolerance=0), r"^svm_tolerance: expected a number in \(0, 0.1\]"),
            (dict(max_iterations=0), r"^max_iterations: expected at least 1"),
            (dict(permutations=-1), r"^permutations: expected 0 to 100000, got -1"),
            (dict(cv=1), r"^cv: expected 0 \(off\) or 2 to 100 folds, got 1"),
            (dict(alpha=1.0), r"^alpha: expected a number in \(0, 1\)"),
            (dict(seed=-1), r"^seed: expected an integer in \[0, 2\^64 - 1\]"),
        ]:
            with self.subTest(options=options):
                self.raises(ValueError, pattern, wamsep.separability, POS, NEG, **options)
        self.raises(ValueError, r"^threads: expected 1 to 256, got 0", wamsep.sweep, EXAMPLE, threads=0)
        self.raises(ValueError, r"^k: 17 is more than the width D = 16 of rows", wamsep.basis, POS - NEG, k=17)
        self.raises(ValueError, r"^k: 200 is more than the width D = 128 of .*example.h5", wamsep.basis_sweep, EXAMPLE, k=200)
        self.raises(ValueError, r"^oversampling: expected 0 to 4096", wamsep.basis, POS - NEG, k=2, oversampling=-1)
        self.raises(ValueError, r"^basis: give either rows, or pos and neg", wamsep.basis, POS - NEG, pos=POS, neg=NEG)
        self.raises(ValueError, r"^layer_groups: give either layers or layer_groups", wamsep.basis_sweep, EXAMPLE, layers=[0],
                    layer_groups=[[0, 1]])
        self.raises(ValueError, r"^layer_groups: a group names a layer twice", wamsep.basis_sweep, EXAMPLE, layer_groups=[[0, 0]])

    def test_option_types(self):
        self.raises(TypeError, r"^separability\(\) got an unexpected keyword argument 'permutation'", wamsep.separability, POS, NEG,
                    permutation=5)
        self.raises(TypeError, r"^sweep\(\) got an unexpected keyword argument 'k'", wamsep.sweep, EXAMPLE, k=3)
        self.raises(TypeError, r"^components: expected an integer, got 3.0", wamsep.separability, POS, NEG, components=3.0)
        self.raises(TypeError, r"^C: expected a number, got '10'", wamsep.separability, POS, NEG, C="10")
        self.raises(TypeError, r"^center: expected True or False, got 1", wamsep.separability, POS, NEG, center=1)
        self.raises(TypeError, r"^scale: expected a str", wamsep.separability, POS, NEG, scale=None)
        self.raises(TypeError, r"^tasks: expected a name or a sequence of names", wamsep.sweep, EXAMPLE, tasks=[0])
        # numpy scalars are numbers.
        wamsep.separability(POS, NEG, components=np.int64(2), C=np.float32(2.5), center=np.bool_(True), permutations=0)

    def test_selection_and_files(self):
        self.raises(ValueError, r"'nosuch' is not in the dump \(it holds task_0, task_1", wamsep.sweep, EXAMPLE, tasks=["nosuch"])
        self.raises(ValueError, r"99 is not in /layers of .*example.h5", wamsep.sweep, EXAMPLE, layers=[99])
        self.raises(ValueError, r"^paths: no dump file given", wamsep.sweep, [])
        missing = WORK / "missing.h5"
        error = self.raises(wamsep.InputError, r"missing.h5", wamsep.sweep, missing)
        self.assertIsInstance(error, OSError)
        not_a_dump = WORK / "not_a_dump.h5"
        not_a_dump.write_text("hello")
        self.raises(wamsep.InputError, r"not_a_dump.h5", wamsep.basis_sweep, not_a_dump, k=2)
        nan_dump = WORK / "nan.h5"
        with h5py.File(nan_dump, "w") as f:
            f.attrs["format_version"] = 1
            f.attrs["model"] = np.bytes_("m")
            f.attrs["module"] = np.bytes_("action")
            f["layers"] = np.array([0])
            f["timesteps"] = np.array([0.0])
            values = np.ones((4, 1, 1, 8), np.float32)
            values[2, 0, 0, 3] = np.nan
            f["perturbations/p/t/pos"] = values
            f["perturbations/p/t/neg"] = np.zeros((4, 1, 1, 8), np.float32)
        self.raises(wamsep.InputError, r"nan.h5: /perturbations/p/t/pos: non-finite value \(NaN\) at sample 2", wamsep.sweep, nan_dump)
        dropped = wamsep.sweep(nan_dump, drop_nonfinite=True, permutations=0)
        self.assertEqual(dropped["dropped_samples"], 1)
        self.assertEqual(list(dropped["rows"]["n_pos"]), [3])

    def test_defaults_are_the_clis(self):
        # The CLI's defaults (README.md): k = 3, C = 10, 100 permutations, no CV, rms scaling, uncentred.
        result = wamsep.separability(POS, NEG)
        self.assertEqual(result["components"], 3)
        self.assertEqual(result["pairing"], "by-index")
        self.assertEqual(len(result["null_hinge"]), 100)
        self.assertNotIn("cv_hinge_loss", result)
        self.assertNotIn("null_labels", result)
        same = wamsep.separability(POS, NEG, components=3, C=10.0, permutations=100, cv=0, scale="rms", center=False,
                                   svm_tolerance=1e-7, seed=20260101, alpha=0.05)
        for name in result:
            np.testing.assert_array_equal(result[name], same[name])
        cyclic = wamsep.separability(POS[:5], NEG, permutations=0)
        self.assertEqual((cyclic["pairing"], cyclic["n_pairs"]), ("cyclic", 12))
        self.assertIn("components=3", wamsep.separability.__doc__)
        self.assertIn("permutations=100", wamsep.separability.__doc__)

    def test_gil_is_released(self):
        # A thread that counts while separability() runs gets to count: the GIL was free meanwhile
        # (holding it, the call would let the counter run at most once).
        pos = rng.normal(size=(30, 64)).astype(np.float32)
        neg = rng.normal(size=(30, 64)).astype(np.float32)
        ticks, done = [0], threading.Event()

        def count():
            while not done.is_set():
                ticks[0] += 1
                time.sleep(0.001)

        counter = threading.Thread(target=count)
        counter.start()
        time.sleep(0.01)
        start, first = time.perf_counter(), ticks[0]
        wamsep.separability(pos, neg, permutations=3000)  # about 0.25 s on the development machine
        elapsed = time.perf_counter() - start
        during = ticks[0] - first
        done.set()
        counter.join()
        if elapsed < 0.05:
            self.skipTest(f"separability() took only {elapsed:.3f} s: too short to tell")
        self.assertGreater(during, 2, f"the counting thread did not run during {elapsed:.3f} s")

if __name__ == "__main__":
    unittest.main(verbosity=2)
