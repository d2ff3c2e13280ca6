#!/bin/sh
# Seed corpus for fuzz_dump_reader: data/example.h5 (libFuzzer keeps its first -max_len bytes),
# small synth dumps of every storage variant, and the bad-input corpus (one file per refusal; not
# the two global-heap files, which hit known HDF5 bugs at once).
# usage: tests/fuzz/make_seeds.sh CLI OUT_DIR   (CLI: a built wam-separability; run from the repository root)
set -eu
cli=$1 out=$2
mkdir -p "$out"
cp data/example.h5 "$out/example.h5"
small="--n-tasks 2 --n-layers 2 --n-timesteps 2 --pairs 4 --dim 24 --groups 0,1"
"$cli" synth -o "$out/synth_f16.h5" $small --dtype float16
"$cli" synth -o "$out/synth_f32_rows.h5" $small --rows 3
"$cli" synth -o "$out/synth_f64_gzip.h5" $small --dtype float64 --gzip
"$cli" synth -o "$out/synth_nochecksum.h5" $small --no-checksum --perturbations camera,noise
"$cli" synth -o "$out/synth_ten_tasks.h5" --n-tasks 10 --n-layers 1 --n-timesteps 1 --pairs 2 --dim 24 --groups none
/usr/bin/python3 tests/reference/make_bad_dumps.py "$out/bad" data/example.h5 > /dev/null
rm "$out"/bad/heap_*.h5  # known HDF5 1.10.8 crash and endless loop: they would stop every run at once
for f in "$out"/bad/*.h5; do mv "$f" "$out/bad_$(basename "$f")"; done
rm -rf "$out/bad"
echo "$(ls "$out" | wc -l) seeds in $out"
