"""Capture with forward hooks on the small DiT (wamsep.tinydit), streamed into a dump: the captured
values equal a direct forward pass at every layer and timestep, `inspect` validates the dump, and
`separability` finds the noise perturbation separable while a same-distribution control stays at
chance. Also: hooks are removed on exit and on an exception, and misuse is a clear error."""
import json
import unittest

import h5py
import numpy as np

from wamsep_testing import WORK, capture_dit, require_torch, run_cli

torch = require_torch()
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT  # noqa: E402

MODEL = TinyDiT(seed=0)
DUMP = WORK / "dit.h5"
N, TASKS = 12, 3
BATCHES = capture_dit(DUMP, MODEL, tasks=TASKS, n=N)


def direct_pooled(batch):
    """The pooled action tokens [B, L, T, D] and rows [B, L, T, R, D] from a forward pass without hooks."""
    _, hidden = MODEL.sample(batch, return_hidden=True)
    rows = torch.stack([torch.stack([h[:, MODEL.action_tokens] for h in step], 1) for step in hidden], 2)
    return rows.mean(3).numpy(), rows.numpy()


class Capture(unittest.TestCase):
    def test_values_equal_a_direct_forward_pass(self):
        with h5py.File(DUMP) as f:
            for name, perturbation, side in (("clean", "noise", "pos"), ("noise", "noise", "neg"), ("control", "control", "neg")):
                pooled, rows = direct_pooled(BATCHES[name])
                for k in range(TASKS):
                    g = f[f"perturbations/{perturbation}/task_{k}"]
                    stored, stored_rows = g[side][()], g[f"{side}_rows"][()]
                    self.assertEqual(stored.shape, (N, len(MODEL.blocks), len(MODEL.timesteps), MODEL.dim))
                    delta = np.abs(stored - pooled[k * N:(k + 1) * N]).max()
                    delta_rows = np.abs(stored_rows - rows[k * N:(k + 1) * N]).max()
                    print(f"{name} task_{k}: max |captured - direct| = {delta:.3g} (pooled), {delta_rows:.3g} (rows) "
                          f"over {stored.shape[1]} layers x {stored.shape[2]} timesteps")
                    self.assertLessEqual(delta, 1e-6)
                    self.assertLessEqual(delta_rows, 1e-6)
            # The clean run is the pos side of every perturbation.
            for p in ("camera", "gripper", "control"):
                np.testing.assert_array_equal(f[f"perturbations/{p}/task_1/pos"][()], f["perturbations/noise/task_1/pos"][()])
            self.assertEqual(f.attrs["format_version"], 1)
            np.testing.assert_array_equal(f["timesteps"][()], MODEL.timesteps)

    def test_inspect_validates_the_dump(self):
        result = run_cli("inspect", DUMP, "--json")
        self.assertEqual(result.stderr, "")  # no warning: every set fits its buffer, one chunk per slab
        info = json.loads(result.stdout)
        self.assertTrue(info["valid"])
        self.assertEqual(info["problems"], [])
        self.assertEqual(info["warnings"], [])
        tasks = info["files"][0]["tasks"]
        self.assertEqual(len(tasks), 4 * TASKS)
        self.assertTrue(all(t["n_pos"] == N and t["n_neg"] == N and t["pairing"] == "by index" for t in tasks))

    def test_separability_finds_noise_and_not_the_control(self):
        if not wamsep.extension_available():
            print("separability check SKIPPED: the compiled extension is not built (WAM_BUILD_PYTHON=OFF)")
            return
        table = wamsep.sweep(str(DUMP), perturbations=["noise", "control"], threads=2)
        summary = table["summary"]
        for i, (p, task) in enumerate(zip(summary["perturbation"], summary["task"])):
            print(f"{p} {task}: best block L{summary['best_block_layer'][i]} hinge {summary['best_block_hinge'][i]:.3f} "
                  f"(chance {summary['chance_hinge'][i]:.3f}, p FWE {summary['best_block_p_fwe'][i]:.4f}); best cell "
                  f"(L{summary['best_layer'][i]}, t {summary['best_timestep'][i]:g}) {summary['best_hinge'][i]:.3f} "
                  f"(chance {summary['chance_best_hinge'][i]:.3f}, p FWE {summary['best_p_fwe'][i]:.4f})")
            if p == "noise":  # separable at its best block and cell, far below chance
                self.assertLessEqual(summary["best_block_p_fwe"][i], 0.05)
                self.assertLessEqual(summary["best_p_fwe"][i], 0.05)
                self.assertLess(summary["best_block_hinge"][i], summary["chance_hinge"][i] - 0.3)
                self.assertLess(summary["best_hinge"][i], 0.25)
            else:  # the same distribution on both sides: chance level
                self.assertGreater(summary["best_block_p_fwe"][i], 0.05)
                self.assertGreater(summary["best_p_fwe"][i], 0.05)


class Hooks(unittest.TestCase):
    def hooks(self):
        return sum(len(b._forward_hooks) for b in MODEL.blocks)

    def test_removed_on_exit_and_on_an_exception(self):
        batch = {k: v[:2] for k, v in BATCHES["clean"].items()}
        sink = wamsep.MemorySink()
        with self.assertRaisesRegex(RuntimeError, "boom"):
            with wamsep.Recorder(MODEL.blocks, sink, timesteps=MODEL.timesteps) as recorder:
                self.assertEqual(self.hooks(), len(MODEL.blocks))
                with recorder.sample("pos", "task_0", "noise"):
                    for t in recorder.steps(MODEL.timesteps):
                        MODEL(batch["image"], batch["proprio"], batch["noise"], t, batch["task"])
                        raise RuntimeError("boom")
        self.assertEqual(self.hooks(), 0)
        self.assertEqual(sink.keys(), [])  # the sample block that raised recorded nothing

    def test_misuse_is_a_clear_error(self):
        batch = {k: v[:2] for k, v in BATCHES["clean"].items()}
        forward = lambda t: MODEL(batch["image"], batch["proprio"], batch["noise"], t, batch["task"])  # noqa: E731
        with wamsep.Recorder(MODEL.blocks, timesteps=MODEL.timesteps) as recorder:
            forward(0.0)  # outside a sample block: not recorded
            with self.assertRaisesRegex(RuntimeError, "outside any timestep"):
                with recorder.sample("pos", "task_0", "noise"):
                    forward(0.0)
            with self.assertRaisesRegex(RuntimeError, "without activations of layer 0 at timestep 749"):
                with recorder.sample("pos", "task_0", "noise"):
                    for t in recorder.steps([999.0, 500.0, 250.0, 0.0]):
                        forward(t)
            # Two passes in one step (classifier-free guidance) are passes 0 and 1: pass 0 is recorded, no
            # error (python/tests/test_clients.py); the same value in two steps of one block is an error.
            with self.assertRaisesRegex(RuntimeError, "ran twice at timestep 999.0 in one sample block, in two steps of that value"):
                with recorder.sample("pos", "task_0", "noise"):
                    for t in recorder.steps([999.0, 749.0, 999.0]):
                        forward(t)
            with self.assertRaisesRegex(ValueError, "4 values for a batch of 2"):
                with recorder.sample(["pos"] * 4, "task_0", "noise"):
                    for t in recorder.steps(MODEL.timesteps):
                        forward(t)
        self.assertEqual(self.hooks(), 0)
        with self.assertRaisesRegex(ValueError, "layers: 2 layer indices for 6 modules"):
            wamsep.Recorder(MODEL.blocks, timesteps=[0.0], layers=[0, 1])

    def test_token_selections_and_a_tuple_output(self):
        class TupleBlock(torch.nn.Module):
            def forward(self, x):
                return (x * 2.0, "extra")

        block = TupleBlock()
        x = torch.arange(2 * 5 * 3, dtype=torch.float32).reshape(2, 5, 3)
        mask = torch.tensor([True, False, True, False, True])
        per_sample = torch.tensor([[True, True, False, False, False], [False, False, False, True, True]])
        expected = {"all": (x * 2).mean(1), "slice": (x * 2)[:, 1:3].mean(1), "mask": (x * 2)[:, mask].mean(1),
                    "index": (x * 2)[:, [4, 0]].mean(1),
                    "per-sample": torch.stack([(x * 2)[0, :2].mean(0), (x * 2)[1, 3:].mean(0)])}
        for name, tokens in (("all", None), ("slice", slice(1, 3)), ("mask", mask), ("index", [4, 0]), ("per-sample", per_sample)):
            sink = wamsep.MemorySink()
            with wamsep.Recorder([block], sink, timesteps=[5.0], tokens=tokens) as recorder:
                with recorder.sample(["pos", "neg"], "task_0", "p", success=[1, 0]) as s:
                    with recorder.timestep(torch.tensor([5.0, 5.0])):
                        block(x)
            np.testing.assert_array_equal(s.indices, [0, 0])
            got = np.concatenate([sink.arrays("p", "task_0", "pos"), sink.arrays("p", "task_0", "neg")])[:, 0, 0]
            np.testing.assert_allclose(got, expected[name].numpy(), rtol=0, atol=1e-6, err_msg=name)
            np.testing.assert_array_equal(sink.success("p", "task_0", "pos"), [1])


if __name__ == "__main__":
    unittest.main(verbosity=2)
