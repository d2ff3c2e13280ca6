"""wamsep.Recorder beside the capture peers nnsight and pyvene, on the same model and inputs, in one run
(docs/benchmarks.md, "Capture peers"): the pooled activations each captures (every block's output,
mean over the action tokens, one denoising step of wamsep.tinydit.TinyDiT) compared (max |delta|
against wamsep's), and each one's time per forward pass over a plain forward pass (the median of
--repeats timed passes after warm-up; ratios from the same run). Needs torch 2.x, nnsight and pyvene
(.venv-torch2, python/requirements-torch2.txt):

    PYTHONPATH=build/python .venv-torch2/bin/python bench/peers_bench.py [--batch 16] [--repeats 30]

A peer that is not installed is reported as such; --require makes that an error (the CTest check,
python_peers, which also fails when a capture differs from wamsep's by more than 1e-6)."""
import argparse
import statistics
import sys
import time

import numpy as np
import torch

import wamsep
from wamsep.tinydit import TinyDiT, episodes


def timed(function, repeats):
    for _ in range(3):
        function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--require", action="store_true", help="fail when nnsight or pyvene is missing")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model = TinyDiT(seed=0)
    batch = episodes(model, 0, args.batch, seed=1)
    t = model.timesteps[1]
    tokens = model.action_tokens
    L = len(model.blocks)
    inputs = (batch["image"], batch["proprio"], batch["noise"], torch.tensor(t), batch["task"])

    def plain():
        with torch.no_grad():
            return model(*inputs)

    recorder = wamsep.Recorder(model.blocks, timesteps=[t], tokens=tokens)

    def ours():
        with torch.no_grad(), recorder.sample("pos", "task_0", "x"), recorder.timestep(t):
            model(*inputs)

    results = {}
    with recorder:
        time_ours = timed(ours, args.repeats)
        ours()
    sink = recorder.sink
    n = args.batch
    values = sink.arrays("x", "task_0", "pos")[-n:, :, 0].astype(np.float64)  # [B, L, D]: the last capture
    time_plain = timed(plain, args.repeats)
    results["wamsep.Recorder"] = (time_ours, values)

    try:
        from nnsight import NNsight
    except ImportError as error:
        NNsight = None
        results["nnsight"] = (None, f"not installed ({error})")
    if NNsight is not None:
        wrapped = NNsight(model)

        def nnsight_capture():
            saved = []  # nnsight runs the with-block's code itself: a comprehension's names do not come back
            with torch.no_grad(), wrapped.trace(*inputs):
                for i in range(L):
                    saved.append(wrapped.blocks[i].output[:, tokens].mean(1).save())
            return [getattr(s, "value", s) for s in saved]

        time_nnsight = timed(nnsight_capture, args.repeats)
        captured = np.stack([s.double().numpy() for s in nnsight_capture()], axis=1)
        results["nnsight"] = (time_nnsight, captured)

    try:
        import pyvene
    except ImportError as error:
        pyvene = None
        results["pyvene"] = (None, f"not installed ({error})")
    if pyvene is not None:
        # pyvene addresses a model's parts through per-model-type tables (as it has for Hugging Face
        # models): TinyDiT's block outputs, and their width from a config object.
        import types

        from pyvene.models.constants import CONST_OUTPUT_HOOK

        pyvene.type_to_module_mapping[TinyDiT] = {"block_output": ("blocks[%s]", CONST_OUTPUT_HOOK)}
        pyvene.type_to_dimension_mapping[TinyDiT] = {"block_output": ("dim",)}
        model.config = types.SimpleNamespace(dim=model.dim)
        model.device = torch.device("cpu")  # pyvene reads it (Hugging Face models have one)
        S = model.patches + 1 + model.chunk
        config = pyvene.IntervenableConfig(representations=[
            pyvene.RepresentationConfig(layer=i, component="block_output", intervention_type=pyvene.CollectIntervention,
                                        max_number_of_units=S)  # collect S x D: every token of the output
            for i in range(L)])
        intervenable = pyvene.IntervenableModel(config, model=model)
        intervenable.disable_model_gradients()
        names = {"image": inputs[0], "proprio": inputs[1], "actions": inputs[2], "t": inputs[3], "task": inputs[4]}
        every = {"base": [[list(range(S))] * args.batch] * L}  # every position of every sample, each block

        def pyvene_capture():
            with torch.no_grad():
                collected = intervenable(base=names, unit_locations=every)[0][-1]
            return [c.reshape(args.batch, S, -1)[:, tokens].mean(1) for c in collected]

        time_pyvene = timed(pyvene_capture, args.repeats)
        captured = np.stack([c.double().numpy() for c in pyvene_capture()], axis=1)
        results["pyvene"] = (time_pyvene, captured)

    print(f"TinyDiT (6 blocks, D = 32, {model.patches + 1 + model.chunk} tokens), batch {args.batch}, one step, "
          f"torch {torch.__version__}, 1 thread; the median of {args.repeats} passes")
    print(f"plain forward: {1e3 * time_plain:.3f} ms")
    print("| capture | ms / pass | over plain | max \\|delta\\| vs wamsep |")
    print("|---|---|---|---|")
    failed = False
    for name, (seconds, captured) in results.items():
        if seconds is None:
            print(f"| {name} | {captured} | | |")
            failed = failed or args.require
            continue
        delta = np.abs(captured - values).max()
        print(f"| {name} | {1e3 * seconds:.3f} | {seconds / time_plain:.3f} | {delta:.3g} |")
        failed = failed or not delta <= 1e-6
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
