"""The Python readers and files from elsewhere (issue 26, item 9): read_gains and read_bases read
each file in a child process first, so that the damaged files of the fault campaign that crashed
h5py (SIGSEGV) or hung it, and those on which h5py raised RuntimeError, are each a ValueError
naming the file, and this process lives on; values that are not finite, shapes that disagree and
an incomplete file are ValueErrors too; WALQR's v^z check fails on a NaN. Also the dynamics file
write_dynamics writes: the checksummed 1.10 format with fixed-length strings, the umask's mode, no
non-finite values, read back by `lqr`. No torch needed."""
import os
import shutil
import time
import unittest
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np

from wamsep_testing import WORK, run_cli
import wamsep
from wamsep.steering import WALQR

FAULTS = Path(__file__).resolve().parent / "faults"
DUMP, BASIS, DYNAMICS, GAINS = (WORK / name for name in ("dump.h5", "basis.h5", "dynamics.h5", "gains.h5"))
run_cli("synth", "-o", DUMP, "--tasks", "1", "--layers", "4", "--timesteps", "2", "--pairs", "8", "--dim", "32",
        "--groups", "none")
run_cli("basis", DUMP, "-k", "3", "-o", BASIS)
_bases = wamsep.read_bases(BASIS)
LAYERS = sorted({int(layer) for b in _bases for layer in b.layers})
TIMESTEPS = sorted({b.timestep for b in _bases}, reverse=True)
T, L = len(TIMESTEPS), len(LAYERS) - 1
_rng = np.random.default_rng(3)
A = 0.5 * _rng.standard_normal((T, L, 3, 3))
wamsep.write_dynamics(DYNAMICS, layers=LAYERS, timesteps=TIMESTEPS, A=A, z_nominal=_rng.standard_normal((T, L + 1, 3)),
                      model=_bases.bases[0].model, perturbation=_bases.bases[0].perturbation, task=_bases.bases[0].task,
                      source="test")
run_cli("lqr", BASIS, DYNAMICS, "-o", GAINS)


def copy_with(source, name, change):
    """A copy of source with change(h5py.File) applied."""
    path = WORK / name
    shutil.copyfile(source, path)
    with h5py.File(path, "r+") as f:
        change(f)
    return path


def set_value(dataset, index, value):
    def change(f):
        if index == ():
            f[dataset][()] = value
            return
        data = f[dataset][()]
        data[index] = value
        f[dataset][...] = data
    return change


class DamagedFiles(unittest.TestCase):
    def test_crashing_and_failing_gains_files_are_value_errors(self):
        files = sorted(FAULTS.glob("gains_fuzz_*.h5"))
        self.assertEqual(len(files), 19)
        kinds = {}
        for path in files:
            with self.assertRaises(ValueError, msg=path.name) as caught:
                wamsep.read_gains(path)
            message = str(caught.exception)
            self.assertIn(path.name, message)
            self.assertNotIn("\n", message)
            kind = "crash contained" if "crashed while reading" in message else "error"
            kinds[kind] = kinds.get(kind, 0) + 1
        print("damaged gains files:", kinds)
        self.assertGreater(kinds.get("crash contained", 0), 0)  # the crashers do crash HDF5 (in the child)

    def test_hangs_are_stopped(self):
        start = time.perf_counter()
        for name in ("hang_lqr_overlap_wdyn.h5", "gheap_lqr_rc-11_0.h5"):
            with self.assertRaises(ValueError) as caught:
                wamsep.read_gains(FAULTS / name, timeout=1)  # reads the root's attributes: HDF5 loops or crashes
            self.assertRegex(str(caught.exception), f"(hung|crashed) while reading .*{name}:/ attribute")
            with self.assertRaises(ValueError):  # refused before those attributes: no /bases
                wamsep.read_bases(FAULTS / name, timeout=1)
        self.assertLess(time.perf_counter() - start, 30)

    def test_h5py_errors_are_value_errors_in_process_too(self):
        # trusted=True: no child; h5py's RuntimeError / OSError still become the documented ValueError.
        for path in sorted(FAULTS.glob("gains_fuzz_runtimeerror_*.h5"))[:4]:
            with self.assertRaises(ValueError) as caught:
                wamsep.read_gains(path, trusted=True)
            self.assertIn("cannot be read", str(caught.exception))
        not_hdf5 = WORK / "not_hdf5.h5"
        not_hdf5.write_bytes(b"plain text, not HDF5\n" * 10)
        for read in (wamsep.read_gains, wamsep.read_bases):
            for trusted in (False, True):
                with self.assertRaises(ValueError):
                    read(not_hdf5, trusted=trusted)
        with self.assertRaises(FileNotFoundError):
            wamsep.read_gains(WORK / "nosuch.h5")

    def test_the_valid_files_read_the_same_with_and_without_the_child(self):
        contained, trusted = wamsep.read_gains(GAINS), wamsep.read_gains(GAINS, trusted=True)
        np.testing.assert_array_equal(contained.K, trusted.K)
        self.assertEqual(len(wamsep.read_bases(BASIS)), len(wamsep.read_bases(BASIS, trusted=True)))
        start = time.perf_counter()
        for _ in range(10):
            wamsep.read_gains(GAINS)
        contained_s = (time.perf_counter() - start) / 10
        start = time.perf_counter()
        for _ in range(10):
            wamsep.read_gains(GAINS, trusted=True)
        print(f"read_gains: {1e3 * contained_s:.1f} ms with the child, {1e3 * (time.perf_counter() - start) / 10:.1f} ms trusted")


class Values(unittest.TestCase):
    def test_gains_values_are_checked(self):
        cases = {
            "K_nan": set_value("K", (0, 0, 0, 0, 0), np.nan),
            "K_inf": set_value("K", (0, 0, 0, 0, 0), np.inf),
            "beta_inf": set_value("beta_target", (0, 0), np.inf),
            "vz_nan": set_value("vz", (0, 0, 0), np.nan),
            "r_zero": set_value("r", 0, 0.0),
            "incomplete": lambda f: f.attrs.__setitem__("complete", np.bool_(False)),
            "no_complete": lambda f: f.attrs.__delitem__("complete"),
            "K_shape": lambda f: (f.__delitem__("K"), f.create_dataset("K", data=np.zeros((T, 1, L, 3)))),
        }
        for name, change in cases.items():
            path = copy_with(GAINS, f"gains_{name}.h5", change)
            with self.assertRaises(ValueError, msg=name) as caught:
                wamsep.read_gains(path)
            self.assertIn(str(path), str(caught.exception))

    def test_a_bit_flipped_in_a_checksummed_K_is_a_value_error(self):
        # With fletcher32 on K (the checksummed format the writers use, issue 26 item 5), a flipped
        # bit in its values is HDF5's read error, which the reader turns into the documented one.
        def checksummed(f):
            K = f["K"][()]
            del f["K"]
            f.create_dataset("K", data=K, chunks=K.shape, fletcher32=True)
        path = copy_with(GAINS, "gains_K_fletcher32.h5", checksummed)
        wamsep.read_gains(path)
        with h5py.File(path, "r") as f:
            offset = f["K"].id.get_chunk_info(0).byte_offset
        data = bytearray(path.read_bytes())
        data[offset + 8] ^= 0x10
        path.write_bytes(bytes(data))
        with self.assertRaisesRegex(ValueError, "/K: cannot be read"):
            wamsep.read_gains(path)

    def test_basis_values_are_checked(self):
        first = _bases.bases[0].path
        cases = {
            "V_nan": set_value(f"{first}/V", (0, 0), np.nan),
            "actadd_inf": set_value(f"{first}/actadd", 0, np.inf),
            "vz_nan": set_value(f"{first}/vz", 0, np.nan),
            "vz_huge": set_value(f"{first}/vz", 0, 1e200),
            "ez_norm_nan": set_value(f"{first}/ez_norm", (), np.nan),
            "ez_norm_empty": lambda f: (f.__delitem__(f"{first}/ez_norm"), f.create_dataset(f"{first}/ez_norm", data=np.zeros(0))),
            "V_1d": lambda f: (f.__delitem__(f"{first}/V"), f.create_dataset(f"{first}/V", data=np.zeros(32, np.float32))),
            "incomplete": lambda f: f.attrs.__setitem__("complete", np.bool_(False)),
        }
        for name, change in cases.items():
            path = copy_with(BASIS, f"basis_{name}.h5", change)
            with self.assertRaises(ValueError, msg=name):
                wamsep.read_bases(path)

    def test_walqr_refuses_a_nan_vz_or_v(self):
        WALQR(BASIS, GAINS)  # the valid pair
        gains = wamsep.read_gains(GAINS)
        vz = gains.vz.copy()
        vz[0, 0, :] = np.nan
        with self.assertRaisesRegex(ValueError, "not finite"):
            WALQR(BASIS, replace(gains, vz=vz))
        bases = wamsep.read_bases(BASIS)
        b = bases.bases[0]
        bases.bases[0] = replace(b, V=np.full_like(b.V, np.nan))
        with self.assertRaisesRegex(ValueError, "not finite"):
            WALQR(bases, gains)
        bases.bases[0] = replace(b, vz=np.full_like(b.vz, np.nan))
        with self.assertRaisesRegex(ValueError, "v\\^z"):
            WALQR(bases, gains)


class DynamicsFile(unittest.TestCase):
    def test_the_format_strings_mode_and_lqr(self):
        with open(DYNAMICS, "rb") as f:
            self.assertEqual(f.read(9)[8], 3)  # superblock version 3: HDF5 1.10, checksummed metadata
        with h5py.File(DYNAMICS, "r") as f:
            self.assertEqual(f.attrs["complete"], True)
            for name in ("format", "model", "perturbation", "task", "source"):
                self.assertFalse(f.attrs.get_id(name).get_type().is_variable_str(), name)
            for name in ("A", "z_nominal", "layers", "timesteps"):
                self.assertTrue(f[name].fletcher32, name)
        old = os.umask(0o022)
        try:
            path = WORK / "dynamics_umask.h5"
            wamsep.write_dynamics(path, layers=LAYERS, timesteps=TIMESTEPS, A=A)
            self.assertEqual(os.stat(path).st_mode & 0o777, 0o644)
        finally:
            os.umask(old)
        self.assertEqual([p.name for p in WORK.iterdir() if ".partial-" in p.name], [])

    def test_non_finite_input_is_refused(self):
        path = WORK / "dynamics_nan.h5"
        bad = {"A": A * np.nan, "z_nominal": np.full((T, L + 1, 3), np.inf), "B": np.full((T, L, 3, 2), np.nan),
               "A_inputs": np.full((2, T, L, 3, 3), np.nan), "timesteps": [np.nan] * T}
        for name, value in bad.items():
            kwargs = {"layers": LAYERS, "timesteps": TIMESTEPS, "A": A, name: value}
            with self.assertRaisesRegex(ValueError, name, msg=name):
                wamsep.write_dynamics(path, **kwargs)
            self.assertFalse(path.exists())


if __name__ == "__main__":
    unittest.main(verbosity=2)
