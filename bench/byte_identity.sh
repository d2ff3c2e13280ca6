#!/usr/bin/env bash
# bench/byte_identity.sh REF_BIN NEW_BIN [WORK_DIR]
#
# Runs every subcommand that writes files with the same fixed options under two binaries (a
# reference build, e.g. today's main, and a new one) and compares every file they write, and what
# they print, with cmp. Inputs: data/example.h5 and test dumps made by REF_BIN's synth (several
# shapes: float16 / float32, unpooled rows, unpaired sides); synth's own dumps are compared too.
# Each binary runs in its own folder with the same relative output names, so paths in the outputs'
# metadata are equal; the chained inputs (a basis for dynamics, dynamics files for lqr and overlap,
# pairwise's OUT_pairs.csv for predict --cases) are each binary's own outputs.
#
# Nothing is excluded: every output is deterministic (run_id is a digest of the options and the
# inputs, not a clock or a random number), so every file must be byte-identical. stderr is compared
# as well (warnings). Exit 0 when all are equal, 1 otherwise (each difference listed).
#
# Takes a few minutes on 2 cores (THREADS=2); nice it on a shared machine.
set -u
if [ $# -lt 2 ]; then
  echo "usage: $0 REF_BIN NEW_BIN [WORK_DIR]" >&2
  exit 2
fi
REF=$(realpath "$1")
NEW=$(realpath "$2")
ROOT=$(cd "$(dirname "$0")/.." && pwd)
WORK=${3:-$(mktemp -d -t byte_identity.XXXXXX)}
THREADS=${THREADS:-2}
EXAMPLE=$ROOT/data/example.h5
IN=$WORK/in
rm -rf "$WORK/ref" "$WORK/new" "$IN"
mkdir -p "$WORK/ref" "$WORK/new" "$IN"
echo "byte identity: $REF vs $NEW in $WORK"

failures=0
steps=0
# run NAME ARGS...: the command under both binaries, in ref/ and new/, stdout to NAME.stdout,
# stderr to NAME.stderr and the exit status to NAME.rc (all compared).
run() {
  local name=$1
  shift
  steps=$((steps + 1))
  for side in ref new; do
    local bin=$REF
    [ "$side" = new ] && bin=$NEW
    (cd "$WORK/$side" && "$bin" "$@" >"$name.stdout" 2>"$name.stderr"; echo $? >"$name.rc")
  done
  if [ "$(cat "$WORK/ref/$name.rc")" != 0 ]; then
    echo "  $name: the reference exited $(cat "$WORK/ref/$name.rc"): $(head -c 300 "$WORK/ref/$name.stderr")"
    failures=$((failures + 1))
  fi
}

# The test dumps, written by the reference (the inputs of both sides).
synth_input() {
  local name=$1
  shift
  "$REF" synth -o "$IN/$name.h5" "$@" >/dev/null || { echo "synth $name failed" >&2; exit 2; }
}
synth_input small --n-tasks 4 --n-layers 4 --n-timesteps 2 --pairs 12 --dim 48 --groups "0,1;2,3" --seed 3
synth_input half --model half-wam --n-tasks 3 --n-layers 3 --n-timesteps 2 --pairs 10 --dim 40 --dtype float16 --groups "0,2" --seed 5
synth_input rows --model rows-wam --n-tasks 2 --n-layers 3 --n-timesteps 2 --pairs 8 --dim 32 --rows 3 --groups none --seed 7
synth_input wide --model wide-wam --n-tasks 3 --n-layers 2 --n-timesteps 3 --pairs 6 --dim 20 --perturbations camera,noise --groups none --seed 9

# synth itself (its dump is a file it writes).
run synth_small synth -o synth_small.h5 --n-tasks 4 --n-layers 4 --n-timesteps 2 --pairs 12 --dim 48 --groups "0,1;2,3" --seed 3
run synth_rows synth -o synth_rows.h5 --n-tasks 2 --n-layers 3 --n-timesteps 2 --pairs 8 --dim 32 --rows 3 --gzip --groups none --seed 7
run synth_f16 synth -o synth_f16.h5 --n-tasks 2 --n-layers 2 --n-timesteps 2 --pairs 8 --dim 24 --dtype float16 --groups none --no-checksum

# inspect prints only.
run inspect_example inspect "$EXAMPLE"
run inspect_json inspect "$IN/small.h5" "$IN/half.h5" "$IN/rows.h5" --json --digest

# separability: the example with the defaults, with CV and the saved nulls; the test dumps.
run sep_example separability "$EXAMPLE" --threads "$THREADS" --layers 0-5 -o sep_example
run sep_cv separability "$EXAMPLE" --threads "$THREADS" --layers 2,7 --timesteps 0,2 --cv 4 --save-null --permutations 30 \
  --scale none -o sep_cv
run sep_small separability "$IN/small.h5" --threads "$THREADS" --center --components 2 -C 3 -o sep_small
run sep_half separability "$IN/half.h5" "$IN/rows.h5" --threads "$THREADS" --permutations 0 -o sep_half
run sep_wide separability "$IN/wide.h5" --threads "$THREADS" --components 16 --markdown -o sep_wide

# pairwise, groups, predict (from dumps, from pairwise's cases, with outcomes), analyze.
run pw_example pairwise "$EXAMPLE" --threads "$THREADS" --layers 0-5 --permutations 20 -o pw_example
run pw_small pairwise "$IN/small.h5" --threads "$THREADS" --permutations 0 --summary mean -o pw_small
run pw_cv pairwise "$IN/half.h5" --threads "$THREADS" --cv 3 --permutations 10 --save-null -o pw_cv
run groups_example groups "$EXAMPLE" --threads "$THREADS" --layers 3-8 --permutations 20 -o groups_example
run groups_small groups "$IN/small.h5" --threads "$THREADS" --permutations 0 --rule threshold --summary best-layer \
  --threshold 0.4 -o groups_small
run predict_example predict "$EXAMPLE" --threads "$THREADS" --layers 3-8 --permutations 20 -o predict_example
# Made-up steering outcomes for every pair of the example's OUT_pairs.csv: fixed numbers per row.
awk -F, 'NR == 1 { print "model,perturbation,source_task,target_task,success_unsteered,success_steered,n_trials"; next }
         { printf "%s,%s,%s,%s,%.2f,%.2f,%d\n", $1, $2, $3, $4, (NR % 7) / 10, (NR % 5) / 5, 20 + NR % 3 }' \
  "$WORK/ref/pw_example_pairs.csv" >"$IN/outcomes.csv"
run predict_cases predict --cases pw_example_pairs.csv -o predict_cases
run predict_outcomes predict --cases pw_example_pairs.csv --outcomes "$IN/outcomes.csv" --threshold 0.3 -o predict_outcomes
mkdir -p "$WORK/ref/analyze_example" "$WORK/new/analyze_example" "$WORK/ref/analyze_small" "$WORK/new/analyze_small"
run analyze_example analyze "$EXAMPLE" --threads "$THREADS" --layers 4-9 --permutations 20 --outcomes "$IN/outcomes.csv" \
  -o analyze_example
run analyze_small analyze "$IN/small.h5" --threads "$THREADS" --permutations 10 --cv 3 -o analyze_small

# basis, then dynamics from the basis, lqr from both, overlap from the dynamics files.
run basis_example basis "$EXAMPLE" --threads "$THREADS" --perturbations camera --tasks task_0 --layers 2-6 -k 6 -o basis_example.h5
run basis_pooled basis "$EXAMPLE" --threads "$THREADS" --perturbations gripper --pool-tasks -k 4 \
  --layer-groups 0-1,2-3+5 -o basis_pooled.h5
run basis_small basis "$IN/small.h5" "$IN/rows.h5" --threads "$THREADS" -k 3 --power-iterations 2 --oversampling 4 -o basis_small.h5
run dyn_example dynamics "$EXAMPLE" basis_example.h5 --perturbations camera --tasks task_0 --layers 2-6 -o dyn_example.h5
run dyn_centred dynamics "$EXAMPLE" basis_example.h5 --perturbations camera --tasks task_0 --layers 2-6 --samples centred \
  --ridge 0.1 -o dyn_centred.h5
run lqr_example lqr basis_example.h5 dyn_example.h5 -o lqr_example.h5
run lqr_nominal lqr basis_example.h5 dyn_centred.h5 --setpoint nominal --lambda 0.5 --chunks 3 --q 2 --q-feature 1 -o lqr_nominal.h5
run lqr_dynamics lqr basis_example.h5 dyn_example.h5 --r-init 0.5 --tau-r 2 --markdown -o lqr_dynamics.h5
run overlap_files overlap dyn_example.h5 dyn_centred.h5 --top 2 --sources files -o overlap_files
run overlap_bases overlap dyn_example.h5 dyn_centred.h5 --top 2 --sources files --bases basis_example.h5 -o overlap_bases

# Compare every file of the two folders (both ways: a file only one side wrote is a difference).
compared=0
while IFS= read -r -d '' file; do
  rel=${file#"$WORK/ref/"}
  compared=$((compared + 1))
  if [ ! -e "$WORK/new/$rel" ]; then
    echo "  missing in new: $rel"
    failures=$((failures + 1))
  elif ! cmp -s "$file" "$WORK/new/$rel"; then
    echo "  differs: $rel ($(cmp "$file" "$WORK/new/$rel" 2>&1 | head -1))"
    failures=$((failures + 1))
  fi
done < <(find "$WORK/ref" -type f -print0 | sort -z)
while IFS= read -r -d '' file; do
  rel=${file#"$WORK/new/"}
  [ -e "$WORK/ref/$rel" ] || { echo "  only in new: $rel"; failures=$((failures + 1)); }
done < <(find "$WORK/new" -type f -print0 | sort -z)

echo "byte identity: $steps commands, $compared files compared (outputs, stdout, stderr, exit status), $failures difference(s)"
[ "$failures" = 0 ]
