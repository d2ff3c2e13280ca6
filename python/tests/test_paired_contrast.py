"""The paired-contrast statistics (docs/method.md, "Paired-contrast statistics (steerability)") and
the transfer table ("Transfer between tasks") against a numpy re-implementation computed directly
from the d_k (no Gram matrix), with the same sign flips: the row's random stream (SplitMix64,
analysis/random_stream.hpp) re-implemented here, the exact enumeration and the Besag-Clifford stop."""
import csv
import unittest

import numpy as np

import wamsep
from wamsep.dump_writer import DumpWriter
from wamsep_testing import WORK, run_cli

M64 = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15
STREAM_BASE = 1 << 63
TRANSFER_BASE = STREAM_BASE + (1 << 40)
BATCH, STOP, EXACT_FREE, MAX_FLIPS, FOLDS, TIE = 256, 10, 12, 1 << 11, 5, 1e-9
CAP = 2.0 ** 23


def mix(z):
    z = np.asarray(z, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def fnv1a(text):
    digest = 0xCBF29CE484222325
    for byte in text.encode():
        digest = ((digest ^ byte) * 0x100000001B3) & M64
    return digest


def task_set_key(names):
    return fnv1a("\n".join(names))


def stream_words(seed, key, index, count):
    """The first `count` outputs of RandomStream(seed, key, index)."""
    state = int(mix(int(mix(seed ^ 0x6A09E667F3BCC908)) ^ key)) ^ int(mix((index + 0x3C6EF372FE94F82B) & M64))
    steps = (state + GOLDEN * np.arange(1, count + 1, dtype=object)) % (1 << 64)
    return mix(np.array([int(s) for s in steps], dtype=np.uint64))


def random_signs(n, count, seed, key, index):
    words_per_flip = (n + 63) // 64
    words = stream_words(seed, key, index, count * words_per_flip).reshape(count, words_per_flip)
    k = np.arange(n)
    bits = (words[:, k // 64] >> (k % 64).astype(np.uint64)) & np.uint64(1)
    return np.where(bits == 1, -1.0, 1.0)  # [count, n]


def exact_signs(n, free):
    v = np.arange(1 << free)[:, None]
    k = np.arange(n)[None, :]
    return np.where((k < free) & (((v >> np.minimum(k, 62)) & 1) == 1), -1.0, 1.0)


def capped(numerator, sd):
    numerator = np.asarray(numerator, dtype=float)
    out = numerator / np.maximum(sd, np.abs(numerator) / CAP)
    return np.where(numerator == 0, 0.0, out)


def row_statistics(pos, neg, signs):
    """[flips, 3]: consistency, cross-fitted effect size, shift-to-spread, straight from the samples."""
    d = (pos - neg).astype(np.float64)  # float32 subtraction, as the tool's
    P = d.shape[0]
    ds = signs[:, :, None] * d[None]
    m = ds.mean(axis=1)
    consistency = (m ** 2).sum(1) / (d ** 2).sum(1).mean()
    z = np.zeros(signs.shape)
    F = min(FOLDS, P)
    trace = (d ** 2).sum()
    for f in range(F):
        held = np.arange(f, P, F)
        rest = np.delete(ds, held, axis=1).sum(axis=1)
        norm = np.linalg.norm(rest, axis=1)
        ok = norm ** 2 > 8 * P * np.finfo(float).eps * trace
        z[:, held] = np.where(ok[:, None], np.einsum("bkd,bd->bk", ds[:, held], rest) / np.where(ok, norm, 1)[:, None], 0)
    effect = capped(z.mean(1), z.std(1, ddof=1))
    clean = np.where(signs[:, :, None] < 0, pos[None].astype(np.float64), neg[None].astype(np.float64))
    norm_m = np.linalg.norm(m, axis=1)
    y = np.einsum("bkd,bd->bk", clean, m / norm_m[:, None])
    shift = capped(norm_m, y.std(1, ddof=1))
    return np.stack([consistency, effect, shift], axis=1)


def consistency_bound(n, c):
    ratio = np.sqrt(n * c)
    return np.exp(-0.5 * (ratio - 1) ** 2) if ratio > 1 else 1.0


def flip_p_values(n, even, statistic, seed, key, base, bounds=()):
    """(p-values, scheme, flips): the tool's exact / sequential sign-flip scheme."""
    observed = statistic(np.ones((1, n)))[0]
    reaches = lambda v: v >= observed - TIE * np.maximum(1, np.abs(observed))
    free = n - 1 if even else n
    if free <= EXACT_FREE:
        values = statistic(exact_signs(n, free))
        return reaches(values).sum(0) / values.shape[0], "exact", values.shape[0]
    reached = np.zeros(len(observed), dtype=int)
    stopped = np.zeros(len(observed), dtype=int)
    drawn, batch = 0, 0
    while drawn < MAX_FLIPS and not stopped.all():
        count = min(BATCH, MAX_FLIPS - drawn)
        hits = reaches(statistic(random_signs(n, count, seed, key, base + batch)))
        for i in range(len(observed)):
            if stopped[i]:
                continue
            cumulative = reached[i] + np.cumsum(hits[:, i])
            at = np.nonzero(cumulative >= STOP)[0]
            if at.size:
                stopped[i] = drawn + at[0] + 1
            reached[i] = cumulative[-1]
        drawn += count
        batch += 1
    p = np.where(stopped > 0, STOP / np.maximum(stopped, 1), (reached + 1) / (MAX_FLIPS + 1))
    for i, bound in enumerate(bounds):
        if bound < 1:
            p[i] = min(1.0, 2 * min(p[i], bound))
    flips = max(int(s) if s else MAX_FLIPS for s in stopped)
    return p, "sequential", flips


def make_row(n, dim, spread, offset, rng, random_signs_=False, independent=False):
    neg = (spread * rng.standard_normal((n, dim))).astype(np.float32)
    base = (spread * rng.standard_normal((n, dim))).astype(np.float32) if independent else neg
    sign = np.where(rng.random(n) < 0.5, -1.0, 1.0) if random_signs_ else np.ones(n)
    pos = (base + sign[:, None] * offset[None] + 0.1 * rng.standard_normal((n, dim))).astype(np.float32)
    return pos, neg


class RowStatistics(unittest.TestCase):
    def check(self, pos, neg, names, seed):
        row = wamsep.separability(pos, neg, names=names, permutations=0, seed=seed)
        key = task_set_key(names)
        observed = row_statistics(pos, neg, np.ones((1, pos.shape[0])))[0]
        p, scheme, flips = flip_p_values(pos.shape[0], True, lambda s: row_statistics(pos, neg, s), seed, key, STREAM_BASE,
                                         [consistency_bound(pos.shape[0], observed[0])])
        d = (pos - neg).astype(np.float64)
        np.testing.assert_allclose(row["contrast_norm"], np.linalg.norm(d.mean(0)), rtol=1e-9)
        np.testing.assert_allclose(row["contrast_mean"], d.mean(0), rtol=1e-6, atol=1e-7)
        for i, name in enumerate(("consistency", "effect_size", "shift_to_spread")):
            np.testing.assert_allclose(row[f"contrast_{name}"], observed[i], rtol=1e-8, err_msg=name)
            np.testing.assert_allclose(row[f"contrast_p_{name}"], p[i], rtol=1e-9, err_msg=f"{name}: p-value")
        self.assertEqual(row["contrast_null"], scheme)
        self.assertEqual(row["contrast_flips"], flips)
        self.assertEqual(row["contrast_note"], "none")
        return row

    def test_exact_sequential_and_stop(self):
        rng = np.random.default_rng(4)
        offset = np.zeros(12)
        offset[0] = 1.0
        # N = 9: exact; N = 20 random signs: stops early; N = 20 consistent offset: runs to the maximum (2048 flips).
        exact = self.check(*make_row(9, 12, 1.0, offset, rng), ["m", "p", "t"], 3)
        self.assertEqual(exact["contrast_null"], "exact")
        early = self.check(*make_row(20, 12, 1.0, offset, rng, random_signs_=True), ["m", "p", "u"], 3)
        self.assertLess(early["contrast_flips"], MAX_FLIPS)
        hidden = self.check(*make_row(20, 12, 10.0, offset, rng), ["m", "p", "v"], 3)  # an offset 1 in a spread 10
        self.assertEqual(hidden["contrast_flips"], MAX_FLIPS)
        self.assertGreater(hidden["contrast_consistency"], 0.8)  # 1 / (1 + 12 x 0.1^2)
        self.assertLess(hidden["contrast_shift_to_spread"], 0.3)
        self.assertGreater(hidden["hinge_loss"], 0.5)  # the hinge calls it barely separable


def transfer_values(da, db, seed, key, base):
    ma, mb = da.mean(0), db.mean(0)
    cos = ma @ mb / (np.linalg.norm(ma) * np.linalg.norm(mb))
    gamma = ma @ mb / (ma @ ma)

    u = db @ ma / np.linalg.norm(ma)

    def along(signs):  # the target's contrasts along m_a, computed from the flipped d_k
        return ((signs[:, :, None] * db[None]).sum(1) @ ma / np.linalg.norm(ma))[:, None]

    bound = np.exp(-u.sum() ** 2 / (2 * (u ** 2).sum())) if u.sum() > 0 else 1.0
    p, scheme, flips = flip_p_values(db.shape[0], False, along, seed, key, base, [bound])
    return {"cosine": cos, "norm_ratio": np.linalg.norm(mb) / np.linalg.norm(ma), "gamma_star": gamma,
            "residual": np.linalg.norm(mb - gamma * ma) / np.linalg.norm(mb),
            "residual_unit_gamma": np.linalg.norm(mb - ma) / np.linalg.norm(mb), "p_cosine": p[0],
            "contrast_null": scheme, "contrast_flips": flips}


class Transfer(unittest.TestCase):
    def test_shared_and_orthogonal_offsets(self):
        rng = np.random.default_rng(9)
        dim, n = 16, 20
        e0, e1 = np.eye(dim)[0], np.eye(dim)[1]
        samples = {"t0": make_row(n, dim, 10.0, 1.0 * e0, rng), "t1": make_row(n, dim, 10.0, 1.5 * e0, rng),
                   "t2": make_row(n, dim, 10.0, 1.0 * e1, rng)}
        path = WORK / "transfer.h5"
        with DumpWriter(path, model="m", module="blocks", layers=[0], timesteps=[0.0]) as writer:
            for task, (pos, neg) in samples.items():
                writer.append("shift", task, "pos", pos[:, None, None, :])
                writer.append("shift", task, "neg", neg[:, None, None, :])
        run_cli("pairwise", path, "-o", WORK / "pw", "--permutations", "0", "--seed", "5")
        with open(WORK / "pw_transfer.csv") as f:
            rows = {(r["source_task"], r["target_task"]): r for r in csv.DictReader(f)}
        self.assertEqual(len(rows), 6)
        tasks = list(samples)
        for (a, b), r in rows.items():
            pair = sorted((a, b), key=tasks.index)
            key = task_set_key(["m", "shift", *pair])
            base = TRANSFER_BASE + (0 if a == pair[0] else 1 << 39)
            da = (samples[a][0] - samples[a][1]).astype(np.float64)
            db = (samples[b][0] - samples[b][1]).astype(np.float64)
            want = transfer_values(da, db, 5, key, base)
            for column, value in want.items():
                if isinstance(value, str) or column == "contrast_flips":
                    self.assertEqual(str(r[column]), str(value), f"{a} -> {b}: {column}")
                elif column == "p_cosine":
                    np.testing.assert_allclose(float(r[column]), value, rtol=1e-9, err_msg=f"{a} -> {b}: {column}")
                else:
                    np.testing.assert_allclose(float(r[column]), value, rtol=1e-6, atol=1e-9, err_msg=f"{a} -> {b}: {column}")
        self.assertLess(float(rows[("t0", "t1")]["residual"]), 0.2)
        self.assertLess(float(rows[("t0", "t1")]["q_cosine"]), 0.01)
        self.assertGreater(float(rows[("t0", "t2")]["residual"]), 0.8)
        with open(WORK / "pw_transfer-groups.csv") as f:
            groups = {}
            for r in csv.DictReader(f):
                groups.setdefault(r["group"], set()).add(r["task"])
        self.assertIn({"t0", "t1"}, groups.values())
        self.assertIn({"t2"}, groups.values())


class Verdicts(unittest.TestCase):
    """predict on a dump made here: a consistent offset hidden in a large spread is ActAdd-steerable
    (at the layer that carries it), a per-pair random-sign shift and added noise are not, and
    nothing is called steerable on a perturbation-free dump."""

    def test_verdicts(self):
        rng = np.random.default_rng(12)
        dim, n = 16, 20
        e0 = np.eye(dim)[0]
        kinds = {("mixed", "hidden"): dict(offset=e0), ("mixed", "signs"): dict(offset=e0, random_signs_=True),
                 ("mixed", "noise"): dict(offset=0 * e0, noise=3.0), ("null", "a"): dict(offset=0 * e0, independent=True),
                 ("null", "b"): dict(offset=0 * e0, independent=True)}
        path = WORK / "verdicts.h5"
        with DumpWriter(path, model="m", module="blocks", layers=[0, 1], timesteps=[0.0]) as writer:
            for (perturbation, task), kind in kinds.items():
                # layer 0: pos and neg independent draws (nothing there); layer 1: the perturbation
                quiet_pos, quiet_neg = make_row(n, dim, 10.0, 0 * e0, rng, independent=True)
                pos, neg = make_row(n, dim, 10.0, kind["offset"], rng, kind.get("random_signs_", False), kind.get("independent", False))
                if "noise" in kind:
                    pos = (neg + kind["noise"] * rng.standard_normal(neg.shape)).astype(np.float32)
                writer.append(perturbation, task, "pos", np.stack([quiet_pos, pos], axis=1)[:, :, None, :])
                writer.append(perturbation, task, "neg", np.stack([quiet_neg, neg], axis=1)[:, :, None, :])
        result = run_cli("predict", path, "-o", WORK / "pr", "--permutations", "20", "--seed", "5")
        with open(WORK / "pr_verdicts.csv") as f:
            rows = {(r["perturbation"], r["task"]): r for r in csv.DictReader(f)}
        hidden = rows[("mixed", "hidden")]
        self.assertEqual(hidden["actadd_verdict"], "steerable", hidden["actadd_reason"])
        self.assertEqual(hidden["actadd_layer"], "1")
        self.assertGreater(float(hidden["hinge_loss"]), 0.5)  # the paper's metric: barely separable
        self.assertEqual(hidden["verdict"], "steerable")
        for key in [("mixed", "signs"), ("mixed", "noise"), ("null", "a"), ("null", "b")]:
            self.assertEqual(rows[key]["actadd_verdict"], "not steerable", f"{key}: {rows[key]['actadd_reason']}")
            self.assertEqual(rows[key]["verdict"], "not steerable", key)
        for key in [("null", "a"), ("null", "b")]:
            self.assertNotEqual(rows[key]["subspace_verdict"], "steerable", key)
        self.assertIn("ActAdd at layer 1 only", result.stdout)


if __name__ == "__main__":
    unittest.main()
