"""The binding's numbers are the CLI's, bit for bit (issue 14, item 4).

Runs `wam-separability separability / pairwise / basis` and the same computation through `wamsep`
on the same input, and compares every number by its bits (numpy arrays as bytes, scalars by their
IEEE representation): every column of every separability row (OUT.h5 /rows, OUT.csv, OUT.json),
the per-task summary (OUT_summary.csv), the arrays of OUT.h5 (points, labels, nulls, folds), the
pairwise matrices, and every basis' V, singular values and the rest of OUT.h5 /bases. Then
`separability()` / `basis()` on arrays read with h5py against the sweep's row / basis for that
(task, layer, timestep). Environment: WAM_CLI (the CLI), WAM_SOURCE_DIR (the repository),
WAM_TEST_DIR (a scratch folder); the module on PYTHONPATH.
"""
import csv
import json
import os
import shutil
import struct
import subprocess
import unittest
from pathlib import Path

import h5py
import numpy as np

import wamsep

CLI = os.environ["WAM_CLI"]
EXAMPLE = Path(os.environ["WAM_SOURCE_DIR"]) / "data" / "example.h5"
WORK = Path(os.environ["WAM_TEST_DIR"])

# A small selection of the example (float16, no /pairs: by index) with every optional column.
EXAMPLE_SELECTION = dict(tasks=["task_0", "task_3"], layers=[0, 5, 11])
EXAMPLE_OPTIONS = dict(permutations=30, cv=3, save_null=True)
EXAMPLE_FLAGS = ["--tasks", "task_0,task_3", "--layers", "0,5,11", "--permutations", "30", "--cv", "3", "--save-null"]
# Every other option away from its default, on a float32 dump with explicit pairs (one sample in
# two pairs: the label-permutation null) and a cyclic task (N+ != N-).
TOY_OPTIONS = dict(components=2, center=True, scale="standardize", C=3.5, svm_tolerance=1e-6, permutations=25, cv=2,
                   seed=12345, alpha=0.2)
TOY_FLAGS = ["--components", "2", "--center", "--scale", "standardize", "-C", "3.5", "--svm-tolerance", "1e-6",
             "--permutations", "25", "--cv", "2", "--seed", "12345", "--alpha", "0.2"]


def run_cli(*args):
    done = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if done.returncode != 0:
        raise AssertionError(f"{CLI} {' '.join(map(str, args))}: exit {done.returncode}\n{done.stderr}")
    return done


def text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def write_toy_dump(path):
    rng = np.random.default_rng(3)
    with h5py.File(path, "w") as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = np.bytes_("toy-wam")
        f.attrs["module"] = np.bytes_("action")
        f["layers"] = np.array([3, 8], dtype=np.int64)
        f["timesteps"] = np.array([0.0, 0.5])
        L, T, D = 2, 2, 24
        shift = rng.normal(size=(1, L, T, D)).astype(np.float32)
        for task, n_pos, n_neg, pairs in [("explicit", 7, 9, [[0, 0], [1, 2], [2, 1], [3, 3], [4, 5], [5, 4], [6, 8], [6, 7]]),
                                          ("cyclic", 6, 10, None)]:
            group = f.create_group(f"perturbations/noise/{task}")
            group["pos"] = (rng.normal(size=(n_pos, L, T, D)) + shift).astype(np.float32)
            group["neg"] = rng.normal(size=(n_neg, L, T, D)).astype(np.float32)
            if pairs is not None:
                group["pairs"] = np.array(pairs, dtype=np.int32)


def same_bits(test, a, b, what):
    """a and b hold the same numbers bit for bit (the same dtype kind and shape too)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind in "US" or b.dtype.kind in "USO":
        test.assertEqual([text(v) for v in a.ravel()], [text(v) for v in b.ravel()], what)
        return
    test.assertEqual(a.shape, b.shape, what)
    test.assertEqual(a.dtype.kind, b.dtype.kind, f"{what}: {a.dtype} vs {b.dtype}")
    test.assertEqual(a.dtype.itemsize, b.dtype.itemsize, f"{what}: {a.dtype} vs {b.dtype}")
    test.assertEqual(np.ascontiguousarray(a).tobytes(), np.ascontiguousarray(b).tobytes(), f"{what}: bits differ")


def same_scalar(test, a, b, what):
    if isinstance(a, float) or isinstance(b, float):
        test.assertEqual(struct.pack("<d", float(a)), struct.pack("<d", float(b)), f"{what}: {a!r} vs {b!r}")
    else:
        test.assertEqual(a, b, what)


def read_csv(path):
    """A plain table (the header row first), without its last column: the run id of the set."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        assert len(row["run_id"]) == 16, row["run_id"]
        del row["run_id"]
    return rows


def csv_cell(value, kind):
    # Doubles are written in shortest round-trip form: float() gives back the exact double.
    if kind == "b":
        assert value in ("true", "false"), value
        return value == "true"
    return float(value) if kind == "f" else int(value) if kind in "iu" else value


def compare_csv(test, path, table, what):
    """Every cell of the CLI's CSV against the binding's columns (vector columns as name_0, name_1, ...)."""
    rows = read_csv(path)
    names = []
    for name, values in table.items():
        names += [name] if values.ndim == 1 else [f"{name}_{i}" for i in range(values.shape[1])]
    test.assertEqual(list(rows[0].keys()), names, f"{what}: columns")
    test.assertEqual(len(rows), len(next(iter(table.values()))), f"{what}: rows")
    for name, values in table.items():
        for r, row in enumerate(rows):
            cells = [row[name]] if values.ndim == 1 else [row[f"{name}_{i}"] for i in range(values.shape[1])]
            mine = [values[r]] if values.ndim == 1 else list(values[r])
            for cell, value in zip(cells, mine):
                kind = values.dtype.kind
                same_scalar(test, csv_cell(cell, kind), value.item() if kind != "U" else str(value), f"{what}: row {r} {name}")


def compare_sweep_files(test, prefix, result):
    """The binding's sweep() against OUT.h5, OUT.csv, OUT.json and OUT_summary.csv."""
    rows = result["rows"]
    with h5py.File(f"{prefix}.h5", "r") as f:
        test.assertEqual(sorted(rows.keys()), sorted(f["rows"].keys()), "rows: column set")
        for name in f["rows"]:
            same_bits(test, rows[name], f["rows"][name][()], f"{prefix}.h5 /rows/{name}")
        arrays = [name for name in f if isinstance(f[name], h5py.Dataset)]
        test.assertTrue({"points", "labels", "point_offsets", "null_hinge"} <= set(arrays), arrays)
        for name in arrays:
            same_bits(test, result[name], f[name][()], f"{prefix}.h5 /{name}")
    compare_csv(test, f"{prefix}.csv", rows, f"{prefix}.csv")
    compare_csv(test, f"{prefix}_summary.csv", result["summary"], f"{prefix}_summary.csv")
    with open(f"{prefix}.json") as f:
        document = json.load(f)
    json_rows = document["rows"]
    test.assertEqual(len(json_rows), len(rows["hinge_loss"]))
    for r, row in enumerate(json_rows):
        for name, values in rows.items():
            if values.ndim == 2:
                for i, v in enumerate(row[name]):
                    same_scalar(test, v, values[r, i].item(), f"{prefix}.json row {r} {name}[{i}]")
            else:
                mine = values[r].item() if values.dtype.kind != "U" else str(values[r])
                same_scalar(test, row[name], mine, f"{prefix}.json row {r} {name}")


class BitIdentity(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(WORK, ignore_errors=True)
        WORK.mkdir(parents=True)
        cls.toy = WORK / "toy.h5"
        write_toy_dump(cls.toy)
        cls.rows_dump = WORK / "rows.h5"
        run_cli("synth", "-o", cls.rows_dump, "--n-tasks", "2", "--n-layers", "4", "--n-timesteps", "2", "--pairs", "8", "--rows",
                "16", "--dim", "64", "--groups", "0,1")

    def test_sweep_equals_separability_command(self):
        run_cli("separability", EXAMPLE, *EXAMPLE_FLAGS, "--threads", "2", "--trusted", "-o", WORK / "example")
        result = wamsep.sweep(EXAMPLE, threads=1, **EXAMPLE_SELECTION, **EXAMPLE_OPTIONS)
        self.assertEqual(len(result["rows"]["hinge_loss"]), 2 * 3 * 2 * 3)  # perturbations x layers x timesteps x tasks
        compare_sweep_files(self, WORK / "example", result)

    def test_sweep_equals_separability_command_every_option(self):
        run_cli("separability", self.toy, *TOY_FLAGS, "--save-null", "--trusted", "-o", WORK / "toy_out")
        result = wamsep.sweep([str(self.toy)], threads=2, save_null=True, **TOY_OPTIONS)
        self.assertEqual(sorted(set(result["rows"]["pairing"])), ["cyclic", "explicit"])
        self.assertEqual(sorted(set(result["rows"]["null"])), ["label-permutation"])
        compare_sweep_files(self, WORK / "toy_out", result)

    def test_pairwise_equals_pairwise_command(self):
        run_cli("pairwise", EXAMPLE, "--tasks", "task_0,task_1,task_2", "--layers", "0,11", "--perturbations", "camera",
                "--permutations", "20", "--trusted", "-o", WORK / "pairwise")
        result = wamsep.pairwise(EXAMPLE, tasks=["task_0", "task_1", "task_2"], layers=[0, 11], perturbations="camera",
                                 permutations=20)
        with h5py.File(WORK / "pairwise.h5", "r") as f:
            self.assertEqual(sorted(result["rows"].keys()), sorted(f["rows"].keys()))
            for name in f["rows"]:
                same_bits(self, result["rows"][name], f["rows"][name][()], f"pairwise.h5 /rows/{name}")
            (matrix,) = result["matrices"]
            group = f[f"pairwise/{matrix['model']}/{matrix['perturbation']}"]
            for name in group:
                same_bits(self, matrix[name], group[name][()], f"pairwise.h5 {group.name}/{name}")

    def compare_basis_file(self, path, bases):
        with h5py.File(path, "r") as f:
            keys = sorted(f["bases"])
            self.assertEqual(len(keys), len(bases))
            for key, basis in zip(keys, bases):
                node = f["bases"][key]
                where = f"{path} /bases/{key}"
                # V is stored as float32: the binding's float64 V rounds to the same bits.
                same_bits(self, basis["V"].astype(np.float32), node["V"][()], f"{where}/V")
                for name in ["singular_values", "explained_variance_cumulative", "ez", "vz", "actadd", "layers"]:
                    same_bits(self, basis[name], node[name][()], f"{where}/{name}")
                for name in ["ez_norm", "n_rows", "rank"]:
                    same_scalar(self, basis[name], node[name][()].item(), f"{where}/{name}")
                for name in ["model", "perturbation", "task", "layer_group", "row_source"]:
                    self.assertEqual(basis[name], text(node.attrs[name]), f"{where}@{name}")
                for name in ["timestep", "total_squared_norm", "passes", "block_rows"]:
                    same_scalar(self, basis[name], node.attrs[name].item(), f"{where}@{name}")

    def test_basis_sweep_equals_basis_command(self):
        run_cli("basis", EXAMPLE, "-k", "8", "--tasks", "task_0,task_1", "--layers", "0,6", "--trusted", "-o", WORK / "basis.h5")
        bases = wamsep.basis_sweep(EXAMPLE, k=8, tasks=["task_0", "task_1"], layers=[0, 6])
        self.assertEqual(len(bases), 2 * 2 * 2 * 3)
        self.compare_basis_file(WORK / "basis.h5", bases)

    def test_basis_sweep_equals_basis_command_streaming_rows(self):
        # Unpooled rows, layer groups, pooled tasks and a budget that streams several blocks per pass.
        run_cli("basis", self.rows_dump, "-k", "8", "--layer-groups", "0-1,2+3", "--pool-tasks", "--memory", "64K",
                "--oversampling", "6", "--power-iterations", "2", "--seed", "99", "--threads", "2", "--trusted", "-o",
                WORK / "rows_basis.h5")
        bases = wamsep.basis_sweep(self.rows_dump, k=8, layer_groups=[[0, 1], [2, 3]], pool_tasks=True, memory=64 * 1024,
                                   oversampling=6, power_iterations=2, seed=99, threads=1)
        self.assertGreater(bases[0]["n_rows"], bases[0]["block_rows"])  # streamed
        self.assertEqual(bases[0]["row_source"], "rows")
        self.compare_basis_file(WORK / "rows_basis.h5", bases)

    def check_row(self, single, result, r, what):
        """separability() on one slab against row r of a sweep: every column and array."""
        rows = result["rows"]
        context = {"model", "perturbation", "task", "layer", "timestep"}
        run_wide = {"q_value", "beats_chance"}  # Benjamini-Hochberg over the run's rows
        self.assertEqual(sorted(set(rows) - context), sorted(set(single) & set(rows)), f"{what}: columns")
        for name in set(rows) - context - run_wide:
            mine = single[name]
            if isinstance(mine, np.ndarray):
                same_bits(self, mine, rows[name][r], f"{what}: {name}")
            else:
                theirs = rows[name][r]
                same_scalar(self, mine, theirs.item() if hasattr(theirs, "item") else str(theirs), f"{what}: {name}")
        same_scalar(self, single["q_value"], single["p_value"], f"{what}: q_value of one row")
        first, last = result["point_offsets"][r], result["point_offsets"][r + 1]
        same_bits(self, single["points"], result["points"][first:last], f"{what}: points")
        same_bits(self, single["labels"], result["labels"][first:last], f"{what}: labels")
        same_bits(self, single["null_hinge"], result["null_hinge"][r], f"{what}: null_hinge")
        if "null_labels" in result:
            K, n = single["null_labels"].shape
            same_bits(self, single["null_labels"].ravel(), result["null_labels"][K * first:K * first + K * n], f"{what}: null_labels")
        if "cv_fold" in result:
            same_bits(self, single["cv_fold"], result["cv_fold"][first:last], f"{what}: cv_fold")

    def check_arrays_against_sweep(self, path, result, options, slabs):
        rows = result["rows"]
        with h5py.File(path, "r") as f:
            model = text(f.attrs["model"])
            layers, timesteps = list(f["layers"][()]), list(f["timesteps"][()])
            for perturbation, task, layer, timestep in slabs:
                group = f[f"perturbations/{perturbation}/{task}"]
                l, t = layers.index(layer), timesteps.index(timestep)
                pos, neg = group["pos"][:, l, t, :], group["neg"][:, l, t, :]
                pairs = group["pairs"][()] if "pairs" in group else None
                (r,) = [i for i in range(len(rows["task"]))
                        if (rows["perturbation"][i], rows["task"][i], rows["layer"][i], rows["timestep"][i]) ==
                        (perturbation, task, layer, timestep)]
                what = f"{path.name} {perturbation}/{task} layer {layer} t {timestep}"
                single = wamsep.separability(pos, neg, pairs, names=(model, perturbation, task), **options)
                self.check_row(single, result, r, what)
                if pos.dtype == np.float16:  # widened exactly: the same numbers from float32 copies
                    widened = wamsep.separability(pos.astype(np.float32), neg.astype(np.float32), pairs,
                                                  names=(model, perturbation, task), **options)
                    self.check_row(widened, result, r, what + " (as float32)")
        same_bits(self, wamsep.benjamini_hochberg(rows["p_value"]), rows["q_value"], f"{path.name}: q_value")

    def test_separability_on_arrays_equals_sweep_row(self):
        result = wamsep.sweep(EXAMPLE, **EXAMPLE_SELECTION, **EXAMPLE_OPTIONS)
        self.check_arrays_against_sweep(EXAMPLE, result, EXAMPLE_OPTIONS,
                                        [("camera", "task_0", 5, 1.0), ("gripper", "task_3", 11, 2.0), ("camera", "task_3", 0, 0.0)])

    def test_separability_on_arrays_equals_sweep_row_every_option(self):
        options = dict(TOY_OPTIONS, save_null=True)
        result = wamsep.sweep(self.toy, **options)
        self.check_arrays_against_sweep(self.toy, result, options, [("noise", "explicit", 8, 0.5), ("noise", "cyclic", 3, 0.0)])

    def test_basis_on_arrays_equals_basis_sweep(self):
        bases = wamsep.basis_sweep(EXAMPLE, k=8, perturbations="camera", tasks="task_1", layers=[6], timesteps=[1.0])
        (expected,) = bases
        with h5py.File(EXAMPLE, "r") as f:
            l, t = list(f["layers"][()]).index(6), list(f["timesteps"][()]).index(1.0)
            group = f["perturbations/camera/task_1"]
            pos, neg = group["pos"][:, l, t, :], group["neg"][:, l, t, :]
        from_sides = wamsep.basis(pos=pos, neg=neg, k=8)
        from_rows = wamsep.basis(pos.astype(np.float32) - neg.astype(np.float32), k=8)
        for name in ["V", "singular_values", "explained_variance_cumulative", "ez", "vz", "actadd"]:
            same_bits(self, from_sides[name], expected[name], f"basis(pos, neg) {name}")
            same_bits(self, from_rows[name], expected[name], f"basis(rows) {name}")
        for name in ["ez_norm", "n_rows", "rank", "total_squared_norm", "passes", "block_rows", "row_source"]:
            same_scalar(self, from_sides[name], expected[name], f"basis(pos, neg) {name}")


if __name__ == "__main__":
    unittest.main(verbosity=2)
