"""The streaming DumpWriter (no torch needed): FORMAT.md's layout (checksummed metadata, fixed-length
strings, compact small datasets, fletcher32), samples appended with N unknown, memory bounded by
buffer_bytes whatever N is, the same numbers as a dump written in one go, and a file that exists
under its name only when complete: an open, aborted or invalid capture leaves nothing the tool takes."""
import gc
import os
import tracemalloc
import unittest

import h5py
import numpy as np

from wamsep_testing import WORK, run_cli
from wamsep.dump_writer import DumpWriter

L, T, D, R = 3, 2, 16, 4
LAYERS, TIMESTEPS = [2, 5, 9], [999.0, 0.5]


def sample(side, task, i):
    """Sample i of a side: deterministic, and neg shifted from pos (a separable perturbation)."""
    rng = np.random.default_rng([task, i])
    x = rng.normal(size=(L, T, D)).astype(np.float32)
    return x + (0.8 if side == "neg" else 0.0)


def rows_of(side, task, i):
    return np.random.default_rng([task, i, 9]).normal(size=(L, T, R, D)).astype(np.float32)


def writer(path, **kwargs):
    return DumpWriter(path, model="toy", module="action", layers=LAYERS, timesteps=TIMESTEPS, **kwargs)


def one_go(path, n):
    """The same samples written in one go, as FORMAT.md's h5py snippet does."""
    with h5py.File(path, "w", libver=("v110", "v110")) as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = np.bytes_("toy")
        f.attrs["module"] = np.bytes_("action")
        f.create_dataset("layers", data=np.array(LAYERS), fletcher32=True)
        f.create_dataset("timesteps", data=np.array(TIMESTEPS), fletcher32=True)
        for task in (0, 1):
            g = f.create_group(f"perturbations/shift/task_{task}")
            for side in ("pos", "neg"):
                x = np.stack([sample(side, task, i) for i in range(n)])
                g.create_dataset(side, data=x, chunks=(n, 1, 1, D), fletcher32=True)


def stream(path, n, batches=(1, 3, 2), **kwargs):
    """n samples per side of two tasks, appended in batches of varying size, sides and tasks interleaved."""
    with writer(path, **kwargs) as w:
        i, b = 0, 0
        while i < n:
            k = min(batches[b % len(batches)], n - i)
            for task in (1, 0):
                for side in ("neg", "pos"):
                    indices = w.append("shift", f"task_{task}", side, np.stack([sample(side, task, j) for j in range(i, i + k)]))
                    np.testing.assert_array_equal(indices, np.arange(i, i + k))
            i, b = i + k, b + 1
        return w


class Layout(unittest.TestCase):
    def test_small_capture_has_the_one_go_layout(self):
        path = WORK / "small.h5"
        w = stream(path, 10)
        self.assertFalse(w.temporary_path.exists())
        with h5py.File(path) as f:
            self.assertEqual(f.attrs["format_version"], 1)
            for name in ("model", "module"):  # fixed-length strings (FORMAT.md "Checksummed metadata")
                self.assertEqual(f.attrs.get_id(name).get_type().get_class(), h5py.h5t.STRING)
                self.assertFalse(f.attrs.get_id(name).get_type().is_variable_str())
            for name in ("layers", "timesteps"):  # inside their checksummed object headers
                self.assertEqual(f[name].id.get_create_plist().get_layout(), h5py.h5d.COMPACT)
            np.testing.assert_array_equal(f["layers"][()], LAYERS)
            ds = f["perturbations/shift/task_0/pos"]
            self.assertEqual((ds.shape, ds.chunks, ds.fletcher32, ds.compression), ((10, L, T, D), (10, 1, 1, D), True, None))
            np.testing.assert_array_equal(ds[()], np.stack([sample("pos", 0, i) for i in range(10)]))
            # HDF5 1.10's format: version-3 superblock (checksummed)
            self.assertGreaterEqual(f.id.get_create_plist().get_version()[0], 2)
        result = run_cli("inspect", path)
        self.assertEqual(result.stderr, "")

    def test_streamed_capture_reads_as_the_one_go_dump(self):
        n = 23
        streamed, reference = WORK / "streamed.h5", WORK / "one_go.h5"
        # One sample is L x T x D x 4 = 384 bytes: chunks of 4 samples, pending samples at most 4608 bytes.
        w = stream(streamed, n, buffer_bytes=6144)
        self.assertEqual(w.chunk_samples, 4)
        one_go(reference, n)
        with h5py.File(streamed) as a, h5py.File(reference) as b:
            for task in (0, 1):
                for side in ("pos", "neg"):
                    ds = a[f"perturbations/shift/task_{task}/{side}"]
                    self.assertEqual((ds.chunks, ds.maxshape[0], ds.fletcher32), ((4, 1, 1, D), None, True))
                    np.testing.assert_array_equal(ds[()], b[f"perturbations/shift/task_{task}/{side}"][()])
        inspect = run_cli("inspect", streamed)  # valid; one warning line says a slab read touches 6 chunks
        self.assertIn("touches 6 chunks", inspect.stderr)
        self.assertEqual(len(inspect.stderr.splitlines()), 1)
        runs = [run_cli("separability", path, "--permutations", "20", "--trusted").stdout for path in (streamed, reference)]
        self.assertEqual(runs[0], runs[1])  # the same numbers, whatever the chunking

    def test_pairs_success_flags_and_rows(self):
        path = WORK / "extras.h5"
        with writer(path) as w:
            pos = w.append("p", "task_0", "pos", np.stack([sample("pos", 0, i) for i in range(3)]),
                           rows=np.stack([rows_of("pos", 0, i) for i in range(3)]), success=[1, 1, 0])
            neg = w.append("p", "task_0", "neg", np.stack([sample("neg", 0, i) for i in range(2)]),
                           rows=np.stack([rows_of("neg", 0, i) for i in range(2)]), success=0)
            w.add_pairs("p", "task_0", [(pos[0], neg[1]), (pos[2], neg[0])])
        with h5py.File(path) as f:
            g = f["perturbations/p/task_0"]
            np.testing.assert_array_equal(g["pairs"][()], [[0, 1], [2, 0]])
            np.testing.assert_array_equal(g["pos_success"][()], [1, 1, 0])
            np.testing.assert_array_equal(g["neg_success"][()], [0, 0])
            self.assertEqual(g["pos_rows"].chunks, (1, 1, 1, R, D))
            np.testing.assert_array_equal(g["neg_rows"][1], rows_of("neg", 0, 1))
        self.assertIn("2 explicit", run_cli("inspect", path).stdout)

    def test_float16(self):
        path = WORK / "half.h5"
        with writer(path, dtype="float16") as w:
            for side in ("pos", "neg"):
                w.append("p", "task_0", side, np.stack([sample(side, 0, i) for i in range(4)]))
        with h5py.File(path) as f:
            self.assertEqual(f["perturbations/p/task_0/pos"].dtype, np.float16)
        run_cli("inspect", path)
        with writer(WORK / "overflow.h5", dtype="float16") as w:
            with self.assertRaisesRegex(ValueError, r"sample 0 is not finite at layer 2, timestep 999.0 \(beyond float16\?\)"):
                w.append("p", "task_0", "pos", np.full((L, T, D), 1e6))
            w.abort()


class Memory(unittest.TestCase):
    def peak(self, n, buffer_bytes):
        path = WORK / f"memory_{n}.h5"
        gc.collect()
        tracemalloc.start()
        try:
            with writer(path, buffer_bytes=buffer_bytes) as w:
                for i in range(n):
                    for side in ("pos", "neg"):
                        w.append("p", "task_0", side, sample(side, 0, i))
                        self.assertLessEqual(w._pending_bytes, buffer_bytes - w.chunk_samples * L * T * D * 4)
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        os.unlink(path)
        return peak

    def test_memory_is_bounded_whatever_n(self):
        buffer_bytes = 64 << 10  # 170 samples of 384 bytes; a capture of 2 x 2000 samples is 1.5 MB
        peaks = [self.peak(n, buffer_bytes) for n in (500, 2000)]
        print(f"peak Python memory with buffer_bytes = {buffer_bytes}: {peaks} bytes for 2 x 500 and 2 x 2000 samples")
        for peak in peaks:
            self.assertLess(peak, buffer_bytes + (64 << 10))  # the buffer plus h5py's and the test's small objects

    def test_a_buffer_smaller_than_two_chunks_is_refused(self):
        with writer(WORK / "tiny_buffer.h5", buffer_bytes=700) as w:
            with self.assertRaisesRegex(ValueError, r"buffer_bytes: 700 bytes cannot hold two chunks of 1 samples of 384 bytes"):
                w.append("p", "task_0", "pos", sample("pos", 0, 0))
            w.abort()


class Validity(unittest.TestCase):
    def test_an_open_capture_is_not_a_dump(self):
        path = WORK / "open.h5"
        w = writer(path, buffer_bytes=4096)
        for i in range(12):  # streamed to disk: chunks of 2 samples
            w.append("p", "task_0", "pos", sample("pos", 0, i))
            w.append("p", "task_0", "neg", sample("neg", 0, i))
        w._file.flush()
        self.assertFalse(path.exists())
        self.assertTrue(w.temporary_path.name.startswith(".open.h5.partial-"))
        # The file being written and a copy of it (what a killed capture leaves behind) are both
        # refused: HDF5 1.10 will not open a file whose superblock says it is open for writing (the
        # flag close() clears), and past that the file has no format_version until close() ends.
        copy = WORK / "open_copy.h5"
        copy.write_bytes(w.temporary_path.read_bytes())
        for candidate in (w.temporary_path, copy):
            message = "HDF5 cannot open it|missing integer attribute 'format_version'"
            result = run_cli("inspect", candidate, check=False)
            self.assertEqual(result.returncode, 1, result.stderr)
            self.assertRegex(result.stderr, message)
        w.abort()
        self.assertFalse(w.temporary_path.exists())
        self.assertFalse(path.exists())

    def test_a_closed_file_without_the_marker_is_not_a_dump(self):
        # The state a kill between close()'s two steps leaves: every value written and the file
        # closed (the superblock's open-for-writing flag cleared), format_version not yet added.
        import wamsep.dump_writer as module

        path = WORK / "unmarked.h5"
        w = writer(path)
        for side in ("pos", "neg"):
            w.append("p", "task_0", side, sample(side, 0, 0))
        w.abort = lambda: None  # keep the temporary, as a killed process does

        def killed(*args, **kwargs):
            raise SystemExit("killed")

        real_file, module.h5py.File = module.h5py.File, killed
        try:
            with self.assertRaises(SystemExit):
                w.close()
        finally:
            module.h5py.File = real_file
        result = run_cli("inspect", w.temporary_path, check=False)
        self.assertEqual(result.returncode, 1)
        self.assertIn("missing integer attribute 'format_version' (expected 1); is this an activation dump?", result.stderr)
        self.assertFalse(path.exists())
        os.unlink(w.temporary_path)

    def test_an_exception_leaves_no_file_and_the_earlier_dump_intact(self):
        path = WORK / "replaced.h5"
        stream(path, 4)
        before = path.read_bytes()
        with self.assertRaisesRegex(KeyError, "interrupted"):
            with writer(path) as w:
                w.append("shift", "task_0", "pos", sample("pos", 0, 0))
                raise KeyError("interrupted")
        self.assertEqual(path.read_bytes(), before)
        self.assertEqual([p.name for p in WORK.glob(".replaced.h5.*")], [])
        stream(path, 5)  # a complete capture replaces it at close
        with h5py.File(path) as f:
            self.assertEqual(f["perturbations/shift/task_0/pos"].shape[0], 5)

    def test_ctrl_c_inside_the_constructor_leaves_no_temporary(self):
        # The r2 campaign's dw_sigint_in_init_leftover.h5: a KeyboardInterrupt between the file's
        # creation and the rest of __init__ left the temporary behind. Interrupt each step in turn.
        import types
        import wamsep.dump_writer as dump_writer

        folder = WORK / "init_interrupt"
        folder.mkdir(exist_ok=True)
        real_h5py, real_compact = dump_writer.h5py, dump_writer._create_compact

        def interrupt(*args, **kwargs):
            raise KeyboardInterrupt

        file_calls = []

        def file_once(*args, **kwargs):  # the first h5py.File (wrapping the new file id) is interrupted
            if not file_calls:
                file_calls.append(1)
                raise KeyboardInterrupt
            return real_h5py.File(*args, **kwargs)

        fake_h5py = types.ModuleType("h5py")
        fake_h5py.__dict__.update(real_h5py.__dict__)
        fake_h5py.File = file_once
        for step, patch in (("wrapping the file", lambda: setattr(dump_writer, "h5py", fake_h5py)),
                            ("writing layers", lambda: setattr(dump_writer, "_create_compact", interrupt))):
            patch()
            try:
                with self.assertRaises(KeyboardInterrupt, msg=step):
                    writer(folder / "dump.h5")
            finally:
                dump_writer.h5py, dump_writer._create_compact = real_h5py, real_compact
            self.assertEqual(sorted(p.name for p in folder.iterdir()), [], step)

    def test_an_invalid_capture_is_refused_at_close(self):
        cases = [
            ("a task without neg", lambda w: w.append("p", "t", "pos", sample("pos", 0, 0)), "/perturbations/p/t: no neg samples"),
            ("flags for some samples", lambda w: (w.append("p", "t", "pos", sample("pos", 0, 0), success=1),
                                                  w.append("p", "t", "pos", sample("pos", 0, 1)),
                                                  w.append("p", "t", "neg", sample("neg", 0, 0))),
             "success flags for 1 of the 2 pos samples"),
            ("a pair out of range", lambda w: (w.append("p", "t", "pos", sample("pos", 0, 0)), w.append("p", "t", "neg", sample("neg", 0, 0)),
                                               w.add_pairs("p", "t", [(0, 0), (0, 1)])), r"pair 1 = \(0, 1\) is out of range"),
            ("rows on one side", lambda w: (w.append("p", "t", "pos", sample("pos", 0, 0), rows=rows_of("pos", 0, 0)[None][0]),
                                            w.append("p", "t", "neg", sample("neg", 0, 0))), "pos has R = 4 rows per sample, neg R = 0"),
            ("nothing", lambda w: None, "no samples were appended"),
        ]
        for what, fill, message in cases:
            path = WORK / "invalid.h5"
            with self.assertRaisesRegex(ValueError, message, msg=what):
                with writer(path) as w:
                    fill(w)
            self.assertFalse(path.exists(), what)
            self.assertFalse(w.temporary_path.exists(), what)

    def test_bad_arguments(self):
        with writer(WORK / "bad.h5") as w:
            for args, message in [(("p", "t", "both", sample("pos", 0, 0)), "side: expected 'pos' or 'neg'"),
                                  (("p/q", "t", "pos", sample("pos", 0, 0)), "perturbation: expected a non-empty name without '/'"),
                                  (("p", "t", "pos", np.zeros((L, T + 1, D))), r"expected \[B, L = 3, T = 2, D\]"),
                                  (("p", "t", "pos", np.full((L, T, D), np.nan)), "sample 0 is not finite at layer 2, timestep 999.0")]:
                with self.assertRaisesRegex(ValueError, message):
                    w.append(*args)
            w.append("p", "t", "pos", sample("pos", 0, 0))
            with self.assertRaisesRegex(ValueError, "D = 8 differs from D = 16"):
                w.append("p", "t", "neg", np.zeros((L, T, 8)))
            w.abort()
        with self.assertRaisesRegex(ValueError, "layers / timesteps: a value appears twice"):
            DumpWriter(WORK / "bad.h5", model="m", module="action", layers=[1, 1], timesteps=[0.0])


if __name__ == "__main__":
    unittest.main(verbosity=2)
