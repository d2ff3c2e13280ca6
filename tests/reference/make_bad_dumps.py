"""Writes a corpus of invalid activation dumps, one per failure mode, for tests/test_bad_input.cpp.

usage: make_bad_dumps.py OUT_DIR VALID_DUMP
Each file is named after the case; the C++ test knows the expected message of each.
"""
import os
import shutil
import sys

import h5py
import numpy as np

out, valid = sys.argv[1], sys.argv[2]
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(5)
L, T, D, N = 3, 2, 16, 6


def dump(name, *, version=1, model="m", module="action", tasks=("task_0",), pos_shape=None, neg_shape=None,
         dtype=np.float32, extra=None, layers=None, timesteps=None, skip=()):
    path = os.path.join(out, name + ".h5")
    with h5py.File(path, "w") as f:
        if "format_version" not in skip:
            f.attrs["format_version"] = version
        if "model" not in skip:
            f.attrs["model"] = model
        f.attrs["module"] = module
        if "layers" not in skip:
            f["layers"] = np.arange(L) if layers is None else layers
        f["timesteps"] = np.arange(T, dtype=np.float64) if timesteps is None else timesteps
        if "perturbations" in skip:
            return path
        for task in tasks:
            g = f.create_group(f"perturbations/camera/{task}")
            for side, shape in (("pos", pos_shape), ("neg", neg_shape)):
                if side in skip:
                    continue
                shape = shape or (N, L, T, D)
                g.create_dataset(side, data=rng.normal(size=shape).astype(dtype), chunks=None)
            if extra:
                extra(g)
    return path


dump("good")
dump("good_other_task", tasks=("task_1",))
dump("missing_format_version", skip=("format_version",))
dump("missing_model", skip=("model",))
dump("wrong_version", version=7)
dump("string_version", version="1")
dump("missing_perturbations", skip=("perturbations",))
dump("missing_layers", skip=("layers",))
dump("missing_neg", skip=("neg",))
dump("pos_rank3", pos_shape=(N, L, D))
dump("neg_wrong_d", neg_shape=(N, L, T, D + 1))
dump("pos_wrong_layers", pos_shape=(N, L + 1, T, D), neg_shape=(N, L + 1, T, D))
dump("n_zero", pos_shape=(0, L, T, D))
dump("integer_values", dtype=np.int32)
dump("other_d", tasks=("task_1",), pos_shape=(N, L, T, D * 2), neg_shape=(N, L, T, D * 2))


def add_pairs(bad):
    def extra(g):
        g["pairs"] = np.array([[0, 0], [1, 99 if bad else 1]])
    return extra


dump("pairs_out_of_range", extra=add_pairs(True))


def string_pos(g):
    del g["pos"]
    g["pos"] = np.array([b"abc"] * N)


dump("string_values", extra=string_pos)


def poison(value):
    def extra(g):
        data = g["neg"][...]
        data[2, 1, 0, 5] = value
        g["neg"][...] = data
    return extra


dump("nan_value", extra=poison(np.nan))
dump("inf_value", extra=poison(np.inf))


def poison_three(g):
    data = g["neg"][...]
    data[3, 2, 1, 0] = np.nan
    data[4, 0, 0, 7] = np.inf
    data[4, 2, 1, 8] = -np.inf
    g["neg"][...] = data


dump("three_non_finite", extra=poison_three)  # inspect counts them per dataset


def rows_with_nan(g):
    for side in ("pos_rows", "neg_rows"):
        g.create_dataset(side, data=rng.normal(size=(N, L, T, 3, D)).astype(np.float32))
    data = g["neg_rows"][...]
    data[4, 1, 1, 2, 3] = np.nan
    g["neg_rows"][...] = data


dump("nan_in_rows", extra=rows_with_nan)  # basis reads rows without a scan and must still say where


def misnamed(g):
    g.move("pos", "positive")


dump("misnamed_pos", extra=misnamed)


def soft_link(g):
    g.move("neg", "neg_data")
    g["neg"] = h5py.SoftLink(g.name + "/neg_data")


dump("soft_link", extra=soft_link)

with open(os.path.join(out, "not_hdf5.h5"), "w") as f:
    f.write("this is a text file, not an activation dump\n")

data = open(valid, "rb").read()
with open(os.path.join(out, "truncated.h5"), "wb") as f:
    f.write(data[: len(data) // 2])
with open(os.path.join(out, "truncated_header.h5"), "wb") as f:
    f.write(data[:600])
# Flip bytes inside the first chunk of data: the fletcher32 checksum must catch it.
flipped = bytearray(data)
with h5py.File(valid, "r") as f:
    first = sorted(f["perturbations"].keys())[0]
    task = sorted(f["perturbations"][first].keys(), key=lambda s: (len(s), s))[0]
    offset = f[f"perturbations/{first}/{task}/pos"].id.get_chunk_info(0).byte_offset
for i in range(64):
    flipped[offset + 100 + i] ^= 0xFF
with open(os.path.join(out, "byte_flipped.h5"), "wb") as f:
    f.write(bytes(flipped))
os.makedirs(os.path.join(out, "a_directory.h5"), exist_ok=True)
# --- Structure checked before any read (issue #6, A) ---
dump("big_endian", dtype=np.dtype(">f4"))  # valid: HDF5 converts on read


def same_values_as_big_endian(g):
    with h5py.File(os.path.join(out, "big_endian.h5"), "r") as big:
        for side in ("pos", "neg"):
            del g[side]
            g.create_dataset(side, data=big["perturbations/camera/task_0/" + side][...].astype("<f4"))


dump("little_endian_twin", extra=same_values_as_big_endian)  # the same values, little endian


def shape_bomb(g):
    del g["pos"]
    g.create_dataset("pos", shape=(10**6, L, T, 10**6), dtype="f4")  # declares ~2.4e13 bytes, stores none


dump("shape_bomb", extra=shape_bomb)


def unwritten(g):
    del g["pos"]
    g.create_dataset("pos", shape=(N, L, T, D), dtype="f4")  # never written: no storage


dump("unwritten_values", extra=unwritten)


def sparse_chunks(g):
    del g["pos"]
    d = g.create_dataset("pos", shape=(N, L, T, D), dtype="f4", chunks=(N, 1, 1, D))
    d[:, 0, 0, :] = 1.0  # one chunk of L * T written


dump("sparse_chunks", extra=sparse_chunks)


def external_storage(g):
    del g["pos"]
    raw = os.path.join(out, "external_raw.bin")
    np.zeros((N, L, T, D), np.float32).tofile(raw)
    g.create_dataset("pos", shape=(N, L, T, D), dtype="f4", external=[(raw, 0, N * L * T * D * 4)])


dump("external_storage", extra=external_storage)


def virtual(g):
    layout = h5py.VirtualLayout(shape=(N, L, T, D), dtype="f4")
    layout[...] = h5py.VirtualSource(os.path.join(out, "good.h5"), "/perturbations/camera/task_0/pos", shape=(N, L, T, D))
    del g["pos"]
    g.create_virtual_dataset("pos", layout)


dump("virtual_dataset", extra=virtual)


def external_link(g):
    del g["neg"]
    g["neg"] = h5py.ExternalLink("good.h5", "/perturbations/camera/task_0/neg")


dump("external_link", extra=external_link)


def plugin_filter(g):
    del g["pos"]
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_chunk((N, 1, 1, D))
    dcpl.set_filter(32001, h5py.h5z.FLAG_OPTIONAL, ())  # blosc's id: a plugin, never loaded
    space = h5py.h5s.create_simple((N, L, T, D))
    h5py.h5d.create(g.id, b"pos", h5py.h5t.IEEE_F32LE, space, dcpl=dcpl).write(
        h5py.h5s.ALL, h5py.h5s.ALL, rng.normal(size=(N, L, T, D)).astype(np.float32))


dump("plugin_filter", extra=plugin_filter)


def chunked(g):
    del g["pos"]
    g.create_dataset("pos", data=rng.normal(size=(N, L, T, D)).astype(np.float32), chunks=(N, 1, 1, D))


# Chunk dims are stored as little-endian uint32 (N, 1, 1, D, element size) in the layout message;
# version-1 object headers carry no checksum, so the patched file still opens.
for name, first in (("chunk_too_big", 200), ("chunk_zero", 0)):
    path = dump(name, extra=chunked)
    raw = bytearray(open(path, "rb").read())
    pattern = np.array([N, 1, 1, D, 4], "<u4").tobytes()
    at = raw.find(pattern)
    assert at >= 0 and raw.find(pattern, at + 1) < 0, name
    raw[at:at + 4] = np.array([first], "<u4").tobytes()
    open(path, "wb").write(bytes(raw))

# Valid, with names holding control bytes, a Markdown pipe and bytes that are not UTF-8: every
# message stays one line and every table one line per row.
control_path = dump("control_char_names", model="m\x1b[31m", tasks=("tab\there", "new\nline", "pipe|bar"))
with h5py.File(control_path, "a") as f:
    f["perturbations/camera"].copy("pipe|bar", b"bad\xffutf8")

# The global heap holds h5py's variable-length strings and has no checksum: HDF5 1.10.8 trusts the
# object sizes in it while reading 'model', before anything of ours sees the bytes. Grown by 64 KiB,
# the first object's size makes it read past the heap collection (SIGSEGV in H5HG_read); grown by
# 256, it loops forever. `inspect --deep` validates in a child process and contains both.
for name, byte in (("heap_crash", 26), ("heap_hang", 25)):
    path = dump(name, model="hooked-wam")
    raw = bytearray(open(path, "rb").read())
    at = raw.find(b"GCOL")
    assert at >= 0 and raw.find(b"hooked-wam", at) == at + 32, "global heap layout"
    raw[at + byte] += 1  # object 1's size: 8 bytes, little endian, from at + 24
    open(path, "wb").write(bytes(raw))
print("wrote", len(os.listdir(out)), "cases to", out, "(with the structure cases)")
