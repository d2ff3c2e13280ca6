"""The Python writers on a full disk (issue 26, items 6 and 7): DumpWriter and write_dynamics in a
private tmpfs (`unshare -m`, or `unshare -rm` without root; skipped with a message where both are
refused), filled so that the disk runs out at many points of a write (the first chunk, a streamed
chunk, the close, the completeness marker): each time an OSError the caller catches, no temporary
left, the earlier file under the name byte-identical, and the process lives on to its normal exit
(it used to die of SIGSEGV when the exception was released)."""
import os
import subprocess
import sys
import unittest

from wamsep_testing import SKIP, WORK

CHILD = r"""
import gc, os, sys
import numpy as np
import wamsep
from wamsep.dump_writer import DumpWriter

disk = sys.argv[1]
L, T, D = 4, 2, 256


def free_bytes():
    s = os.statvfs(disk)
    return s.f_bavail * s.f_frsize


def fill(leave):
    # A filler that leaves `leave` bytes free (tmpfs counts whole pages).
    with open(os.path.join(disk, "filler"), "wb") as f:
        f.write(b"\0" * max(0, free_bytes() - int(leave)))


def unfill():
    os.unlink(os.path.join(disk, "filler"))


def dump(path, seed, n, buffer_bytes):
    rng = np.random.default_rng(seed)
    with DumpWriter(path, model="m", module="action", layers=range(L), timesteps=[1.0, 0.0], buffer_bytes=buffer_bytes) as w:
        for side in ("pos", "neg"):
            for _ in range(n):
                w.append("p", "t", side, rng.standard_normal((4, L, T, D)).astype(np.float32))


def dynamics(path, seed, n):
    rng = np.random.default_rng(seed)
    wamsep.write_dynamics(path, layers=[0, 1, 2], timesteps=[1.0, 0.0], A=rng.standard_normal((2, 2, 8, 8)),
                          A_inputs=rng.standard_normal((n, 2, 2, 8, 8)))


def check(name, write_earlier, write_new, leaves):
    path = os.path.join(disk, name)
    write_earlier(path)
    earlier = open(path, "rb").read()
    failures = 0
    for leave in leaves:
        fill(leave)
        raised = False
        try:
            write_new(path)
        except OSError as error:  # the full disk: caught, and the process goes on
            raised = True
            del error
        failures += raised
        gc.collect()
        unfill()
        left = sorted(f for f in os.listdir(disk) if f != name)
        assert left == [], (name, leave, left)
        now = open(path, "rb").read()
        if raised:
            assert now == earlier, (name, leave, "the earlier file changed")
        earlier = now  # the disk had room: a complete new file, the earlier one of the next round
    print(f"{name}: {failures} of {len(leaves)} writes met a full disk: OSError, earlier file byte-identical", flush=True)
    assert failures >= len(leaves) // 2, failures
    os.unlink(path)


M = 1 << 20
leaves = [0, 4096, M, 2 * M, 3 * M, 4 * M, 5 * M, 6 * M, 6.5 * M, 7 * M, 7.5 * M, 8 * M, 9 * M]
# Set in one piece at close (a big buffer) and streamed in 8-sample chunks (a small one).
check("one_piece.h5", lambda p: dump(p, 1, 10, 256 << 20), lambda p: dump(p, 2, 80, 256 << 20), leaves)
check("streamed.h5", lambda p: dump(p, 1, 10, 8 * 4 * L * T * D * 4), lambda p: dump(p, 2, 80, 8 * 4 * L * T * D * 4), leaves)
check("dynamics.h5", lambda p: dynamics(p, 1, 100), lambda p: dynamics(p, 2, 300), [0, 4096, 100000, 200000, 300000, 500000])
# A failed append gives the capture up: later appends are a ValueError, not writes into a broken file.
fill(3 * M)
w = DumpWriter(os.path.join(disk, "given_up.h5"), model="m", module="a", layers=range(L), timesteps=[1.0, 0.0],
               buffer_bytes=8 * 4 * L * T * D * 4)
try:
    for _ in range(500):
        w.append("p", "t", "pos", np.ones((4, L, T, D), np.float32))
    raise AssertionError("the disk never filled")
except OSError:
    pass
assert w.closed
try:
    w.append("p", "t", "pos", np.ones((4, L, T, D), np.float32))
    raise AssertionError("an append after the failure was taken")
except ValueError:
    pass
unfill()
assert os.listdir(disk) == [], os.listdir(disk)
gc.collect()
print("alive", flush=True)
"""


def namespace_command():
    """The unshare prefix that can mount a tmpfs here, or None."""
    for prefix in (["unshare", "-m"], ["unshare", "-rm"]):
        try:
            probe = subprocess.run(prefix + ["sh", "-c", f"mount -t tmpfs -o size=64k tmpfs {WORK}"], capture_output=True,
                                   timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if probe.returncode == 0:
            return prefix
    return None


class FullDisk(unittest.TestCase):
    def test_the_python_writers_on_a_full_disk(self):
        prefix = namespace_command()
        if prefix is None:
            print("SKIPPED: no private tmpfs (`unshare -m` and `unshare -rm` are refused here)", flush=True)
            sys.exit(SKIP)
        disk = WORK / "disk"
        disk.mkdir(exist_ok=True)
        script = WORK / "full_disk_child.py"
        script.write_text(CHILD)
        result = subprocess.run(prefix + ["sh", "-c", 'mount -t tmpfs -o size=12m tmpfs "$1" && exec "$2" "$3" "$1"', "sh",
                                          str(disk), sys.executable, str(script)],
                                capture_output=True, text=True, timeout=100, env=dict(os.environ))
        print(result.stdout, end="")
        self.assertEqual(result.returncode, 0, f"exit {result.returncode}\n{result.stdout}\n{result.stderr[-3000:]}")
        self.assertTrue(result.stdout.rstrip().endswith("alive"), result.stdout)


if __name__ == "__main__":
    unittest.main(verbosity=2)
