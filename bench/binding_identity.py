#!/usr/bin/python3
"""bench/binding_identity.py REF_PYTHONPATH NEW_PYTHONPATH: the Python binding before and after.

Runs the same calls of wamsep's compiled functions (separability on arrays, sweep, pairwise,
basis, basis_sweep, benjamini_hochberg) under two builds of the package, each in its own process,
and compares what they return: the same keys in the same order, the same Python types, numpy
arrays of the same dtype, shape and bits, the same strings and numbers. Exit 0 when all are equal,
1 otherwise (each difference listed). bench/byte_identity.sh does the same for the CLI's files.
"""
import pickle
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = str(ROOT / "data" / "example.h5")


def calls():
    """What each side runs: name -> result (under the side's PYTHONPATH)."""
    import h5py
    import numpy as np
    import wamsep

    with h5py.File(EXAMPLE, "r") as f:
        model = f.attrs["model"]
        model = model.decode() if isinstance(model, bytes) else str(model)
        pos = f["perturbations/camera/task_0/pos"][:, 3, 1, :]
        neg = f["perturbations/camera/task_0/neg"][:, 3, 1, :]
    out = {}
    out["separability"] = wamsep.separability(pos, neg, names=(model, "camera", "task_0"), permutations=30)
    out["separability_cv"] = wamsep.separability(pos, neg, cv=4, permutations=20, save_null=True, components=2)
    out["separability_plain"] = wamsep.separability(pos.astype(np.float32), neg, permutations=0, scale="none")
    out["sweep"] = wamsep.sweep(EXAMPLE, layers=[0, 5], timesteps=[0, 2], permutations=20, threads=2)
    out["sweep_cv"] = wamsep.sweep(EXAMPLE, tasks=["task_1", "task_2"], layers=[7], cv=3, save_null=True, threads=2)
    out["pairwise"] = wamsep.pairwise(EXAMPLE, tasks=["task_0", "task_1", "task_2"], layers=[0, 11], permutations=20, threads=2)
    out["pairwise_plain"] = wamsep.pairwise(EXAMPLE, perturbations="gripper", layers=[4], permutations=0, threads=2)
    out["basis"] = wamsep.basis(pos=pos, neg=neg, k=4)
    out["basis_sweep"] = wamsep.basis_sweep(EXAMPLE, perturbations="camera", tasks="task_0", layers=[2, 3], k=4, threads=2)
    out["benjamini_hochberg"] = wamsep.benjamini_hochberg(np.array([0.01, 0.2, 0.03, 0.5]))
    return out


def differences(a, b, where):
    import numpy as np

    if type(a) is not type(b):
        return [f"{where}: type {type(a).__name__} vs {type(b).__name__}"]
    if isinstance(a, dict):
        if list(a) != list(b):
            return [f"{where}: keys {list(a)} vs {list(b)}"]
        return [d for key in a for d in differences(a[key], b[key], f"{where}[{key!r}]")]
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return [f"{where}: length {len(a)} vs {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    if isinstance(a, np.ndarray):
        if a.dtype != b.dtype or a.shape != b.shape:
            return [f"{where}: {a.dtype}{a.shape} vs {b.dtype}{b.shape}"]
        same = a.tobytes() == b.tobytes() if a.dtype.kind != "U" else a.tolist() == b.tolist()
        return [] if same else [f"{where}: values differ"]
    if isinstance(a, float):
        return [] if np.float64(a).tobytes() == np.float64(b).tobytes() else [f"{where}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{where}: {a!r} vs {b!r}"]


def main():
    if len(sys.argv) == 2:  # one side: pickle its results to stdout
        sys.stdout.buffer.write(pickle.dumps(calls()))
        return 0
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    results = []
    for path in sys.argv[1:]:
        run = subprocess.run([sys.executable, __file__, "one"], capture_output=True, env={"PYTHONPATH": path, "PATH": "/usr/bin:/bin"})
        if run.returncode != 0:
            print(f"{path}: failed:\n{run.stderr.decode()}", file=sys.stderr)
            return 1
        results.append(pickle.loads(run.stdout))
    found = differences(results[0], results[1], "wamsep")
    for line in found:
        print("  " + line)
    print(f"binding identity: {len(results[0])} calls compared, {len(found)} difference(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
