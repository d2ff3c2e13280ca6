"""Interrupted captures: a capture process (DumpWriter, the part of a capture that touches the disk)
is killed at random points, 20 times, by SIGKILL, SIGTERM, SIGINT and SIGHUP; every file it leaves
is given to `wam-separability inspect` (untrusted, the default), and any file the tool accepts must
be the complete capture, value for value. A complete file only ever has the dump's name; SIGINT
(KeyboardInterrupt) leaves no file at all."""
import os
import random
import signal
import subprocess
import sys
import time
import unittest

import h5py
import numpy as np

from wamsep_testing import WORK, run_cli

N, L, T, D = 40, 4, 2, 32
CHILD = f"""
import os, sys, time
import numpy as np
from wamsep.dump_writer import DumpWriter
real_fsync = os.fsync
def slow_fsync(fd):  # widens the windows between close()'s steps, so that kills land in them too
    time.sleep(0.04)
    real_fsync(fd)
os.fsync = slow_fsync
with DumpWriter(sys.argv[1], model="m", module="action", layers=range({L}), timesteps=[1.0, 0.0],
                buffer_bytes=16 * {L * T * D * 4}) as w:
    print("started", flush=True)
    for i in range({N}):
        for side in ("pos", "neg"):
            w.append("p", "task_0", side, np.random.default_rng([i, side == "neg"]).normal(size=({L}, {T}, {D})))
        time.sleep(0.004)
print("closed", flush=True)
"""


def expected(side):
    return np.stack([np.random.default_rng([i, side == "neg"]).normal(size=(L, T, D)) for i in range(N)]).astype(np.float32)


class InterruptedCapture(unittest.TestCase):
    def capture(self, folder):
        child = subprocess.Popen([sys.executable, "-c", CHILD, str(folder / "dump.h5")], stdout=subprocess.PIPE, text=True)
        self.assertEqual(child.stdout.readline(), "started\n")
        return child

    def test_the_tool_never_accepts_a_partial_file(self):
        folder = WORK / "kills"
        folder.mkdir(exist_ok=True)
        for leftover in folder.iterdir():
            leftover.unlink()
        child = self.capture(folder)
        start = time.perf_counter()
        child.wait()
        duration = time.perf_counter() - start
        self.assertEqual(child.returncode, 0)
        (folder / "dump.h5").unlink()
        rng = random.Random(16)
        signals = [signal.SIGKILL] * 8 + [signal.SIGTERM] * 4 + [signal.SIGINT] * 4 + [signal.SIGHUP] * 4
        rng.shuffle(signals)
        outcomes = {}
        for run, sig in enumerate(signals):
            child = self.capture(folder)
            time.sleep(rng.uniform(0, 1.1 * duration))
            child.send_signal(sig)
            child.wait()
            child.stdout.close()
            files = sorted(folder.iterdir())
            for path in files:
                result = run_cli("inspect", path, check=False)
                accepted = result.returncode == 0
                if accepted:  # a complete capture: every sample, exactly
                    with h5py.File(path) as f:
                        for side in ("pos", "neg"):
                            np.testing.assert_array_equal(f[f"perturbations/p/task_0/{side}"][()], expected(side))
                else:
                    self.assertIn(result.returncode, (1, 5), result.stderr)
                    self.assertNotEqual(path.name, "dump.h5", "a file under the dump's name must be complete")
                kind = "complete" if accepted else result.stderr.strip().split(f"{path}: ", 1)[-1][:70]
                outcomes.setdefault((signal.Signals(sig).name, kind), 0)
                outcomes[(signal.Signals(sig).name, kind)] += 1
            if sig == signal.SIGINT and child.returncode != 0:  # KeyboardInterrupt: the writer removed its file
                self.assertEqual([p.name for p in files if p.name != "dump.h5"], [])
            if not files:
                outcomes.setdefault((signal.Signals(sig).name, "no file left"), 0)
                outcomes[(signal.Signals(sig).name, "no file left")] += 1
            for path in files:
                path.unlink()
        for (name, kind), count in sorted(outcomes.items()):
            print(f"{name:8} {count:2} x {kind}")
        refused = sum(c for (n, k), c in outcomes.items() if k not in ("complete", "no file left"))
        self.assertGreater(refused, 0, "no kill landed in the middle of a capture")


if __name__ == "__main__":
    unittest.main(verbosity=2)
