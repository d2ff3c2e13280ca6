"""Capture benchmark: what wamsep's hooks and streaming writer cost, in one run.

usage: PYTHONPATH=build/python /usr/bin/python3 bench/capture_bench.py [--build build] [--small] [--chunk-samples C]

1. Capture overhead on the test DiT (wamsep.tinydit.TinyDiT, CPU, 1 thread): the DDIM sampler over a
   batch, plain against the same runs under a Recorder streaming into an open DumpWriter (hooks on
   every block, pooling over the action tokens, the appends), pooled only and with rows; the runs
   alternate and the fastest of each kind counts. The writer's fixed cost per file (creating it,
   and close(): the last writes, two fsyncs, the marker and the rename) is timed apart. Target: at
   most 1.15.
2. The sweep on a streamed dump: the same values (3 tasks x 28 layers x 5 timesteps x 120 pairs,
   D = 2048, float32, fletcher32: 826 MB) written by a DumpWriter one sample at a time with its
   default buffer (256 MiB: chunks of 58 samples, 3 per slab; --chunk-samples C for smaller ones),
   and in one go by h5py as FORMAT.md advises (one chunk per slab); `wam-separability separability
   --trusted` on each, with the default chance level (100 permutations) and without
   (--permutations 0, where reads weigh most), each dump dropped from the page cache and read back
   first, alternating, the fastest of --repeats; wall and CPU seconds. Target: at most 1.3.
"""
import argparse
import os
import sys
import time

import h5py
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, here)
from bench_util import run_usage, settle_page_cache  # noqa: E402

parser = argparse.ArgumentParser()
parser.add_argument("--build", default=os.path.join(here, "..", "build"))
parser.add_argument("--work", default="/tmp/wam-bench")
parser.add_argument("--small", action="store_true", help="a quick run: 3 tasks x 12 layers x 5 timesteps x 120 pairs, D = 256")
parser.add_argument("--chunk-samples", type=int, help="c of the streamed dump (default: the writer's, from its buffer)")
parser.add_argument("--runs", type=int, default=10, help="sampler runs per measurement in part 1")
parser.add_argument("--batch", type=int, default=16)
parser.add_argument("--only", choices=("capture", "sweep"), help="run part 1 (capture) or part 2 (sweep) only")
parser.add_argument("--repeats", type=int, default=5, help="alternating rounds of each measurement; the fastest counts")
args = parser.parse_args()
sys.path.insert(0, os.path.join(args.build, "python"))
import torch  # noqa: E402
import wamsep  # noqa: E402
from wamsep.tinydit import TinyDiT, episodes  # noqa: E402

os.makedirs(args.work, exist_ok=True)
tool = os.path.join(args.build, "cli", "wam-separability")

# ---------------------------------------------------------------- 1. hooks + writer against a plain forward
model = TinyDiT(seed=0)
batch = episodes(model, 0, args.batch, seed=1)
path = os.path.join(args.work, "capture_bench_dit.h5")


def plain():
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(args.runs):
        model.sample(batch)
    return time.perf_counter() - start, time.process_time() - cpu


def captured(recorder):
    start, cpu = time.perf_counter(), time.process_time()
    for i in range(args.runs):
        with recorder.sample("pos" if i % 2 == 0 else "neg", "task_0", "noise"):
            model.sample(batch, steps=recorder.steps(model.timesteps))
    return time.perf_counter() - start, time.process_time() - cpu


torch.set_num_threads(1)
plain()  # warm-up
times = {"plain": [], "pooled": [], "pooled + rows": [], "open + close": []}
for _ in range(0 if args.only == "sweep" else args.repeats):
    times["plain"].append(plain())
    for kind, rows in (("pooled", False), ("pooled + rows", True)):
        start = time.perf_counter()
        dump = wamsep.DumpWriter(path, model="tiny-dit", module="action", layers=range(len(model.blocks)),
                                 timesteps=model.timesteps)
        fixed = time.perf_counter() - start
        with wamsep.Recorder(model.blocks, dump, tokens=model.action_tokens, rows=rows) as recorder:
            times[kind].append(captured(recorder))
        start = time.perf_counter()
        dump.close()
        times["open + close"].append(fixed + time.perf_counter() - start)
if times["plain"]:
    base, base_cpu = min(t for t, _ in times["plain"]), min(c for _, c in times["plain"])
    forwards = args.runs * len(model.timesteps)
    print(f"1. capture on the test DiT ({len(model.blocks)} blocks, D = {model.dim}, {args.batch} samples x "
          f"{len(model.timesteps)} steps per run, {args.runs} runs, torch {torch.__version__}, 1 thread), fastest of {args.repeats}:")
    print(f"   plain forward                  {base:7.3f} s, CPU {base_cpu:.3f} s ({1e3 * base / forwards:.2f} ms per forward)")
    for kind in ("pooled", "pooled + rows"):
        t, c = min(t for t, _ in times[kind]), min(c for _, c in times[kind])
        print(f"   hooks + writer, {kind:14} {t:7.3f} s, CPU {c:.3f} s: ratio {t / base:.3f} (CPU {c / base_cpu:.3f}); "
              "target <= 1.15")
    print(f"   the writer's fixed cost per file (create + close, 2 fsyncs): {1e3 * min(times['open + close']):.0f} ms")
if args.only == "capture":
    sys.exit(0)

# ---------------------------------------------------------------- 2. the sweep on a streamed dump
tasks, L, T, pairs, D = (3, 12, 5, 120, 256) if args.small else (3, 28, 5, 120, 2048)
layers, timesteps = list(range(L)), [float(t) for t in range(T)]
streamed = os.path.join(args.work, f"capture_bench_streamed_{tasks}x{L}x{T}x{pairs}x{D}_c{args.chunk_samples or 'default'}.h5")
one_go = os.path.join(args.work, f"capture_bench_one_go_{tasks}x{L}x{T}x{pairs}x{D}.h5")


def sample(task, side, i):
    x = np.random.default_rng([task, i]).normal(size=(L, T, D)).astype(np.float32)
    if side == "neg":  # a planted shift along one direction per task, growing with depth
        x[:, :, task] += np.linspace(0.2, 2.0, L, dtype=np.float32)[:, None]
    return x


if not os.path.exists(streamed):
    sample_bytes = L * T * D * 4
    start = time.perf_counter()
    buffer = {} if args.chunk_samples is None else {"buffer_bytes": 4 * args.chunk_samples * sample_bytes}
    with wamsep.DumpWriter(streamed + ".tmp", model="bench", module="action", layers=layers, timesteps=timesteps,
                           **buffer) as w:
        for task in range(tasks):
            for i in range(pairs):
                for side in ("pos", "neg"):
                    w.append("shift", f"task_{task}", side, sample(task, side, i))
    os.replace(streamed + ".tmp", streamed)
    print(f"   wrote {streamed} in {time.perf_counter() - start:.1f} s")
if not os.path.exists(one_go):
    with h5py.File(one_go + ".tmp", "w", libver=("v110", "v110")) as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = np.bytes_("bench")
        f.attrs["module"] = np.bytes_("action")
        f.create_dataset("layers", data=np.array(layers), fletcher32=True)
        f.create_dataset("timesteps", data=np.array(timesteps), fletcher32=True)
        for task in range(tasks):
            g = f.create_group(f"perturbations/shift/task_{task}")
            for side in ("pos", "neg"):
                x = np.stack([sample(task, side, i) for i in range(pairs)])
                g.create_dataset(side, data=x, chunks=(pairs, 1, 1, D), fletcher32=True)
    os.replace(one_go + ".tmp", one_go)
with h5py.File(streamed) as f:
    chunks = f["perturbations/shift/task_0/pos"].chunks
print(f"2. separability sweep, {tasks} tasks x {L} layers x {T} timesteps x {pairs} pairs, D = {D}, float32 + fletcher32 "
      f"({os.path.getsize(one_go) / 1e6:.0f} MB): streamed chunks {chunks} ({-(-pairs // chunks[0])} per slab) "
      f"against one chunk per slab")
for label, options in (("default chance level", []), ("--permutations 0", ["--permutations", "0"])):
    results = {}
    for _ in range(args.repeats):
        for name, dump in (("one go", one_go), ("streamed", streamed)):
            settle_page_cache(dump)
            seconds, cpu, rss, out = run_usage([tool, "separability", dump, "--trusted", "--threads", "2", *options])
            results.setdefault(name, []).append((seconds, cpu, out))
    one, streaming = min(results["one go"]), min(results["streamed"])
    cpu_one, cpu_streamed = min(r[1] for r in results["one go"]), min(r[1] for r in results["streamed"])
    same = one[2] == streaming[2]
    print(f"   {label:20}: one go {one[0]:.3f} s, streamed {streaming[0]:.3f} s, ratio {streaming[0] / one[0]:.3f} "
          f"(target <= 1.3); CPU {cpu_one:.2f} s against {cpu_streamed:.2f} s, ratio {cpu_streamed / cpu_one:.3f}; "
          f"same table: {same}")
