#!/usr/bin/env bash
# bench/contrast_cost.sh BIN [BIN...] -- DUMP [DUMP...]
#
# What the paired-contrast statistics cost: separability and pairwise with `--permutations 5 -o`
# on each dump, under each binary, one after the other (the same machine state), printing wall and
# user seconds and the user-time ratio to the first binary. There is no switch that turns the
# contrast statistics off, so the first binary is meant to be one without them (e.g. a build of
# b979ba3, before they existed), the others today's and a candidate. The outputs of the binaries
# after the first are compared with cmp (the contrast p-values must not change).
#
# example: bench/contrast_cost.sh /work/ref/wam-separability main/build/cli/wam-separability \
#            build/cli/wam-separability -- data/example.h5 /tmp/wam-bench/paper_plain.h5
# (bench/separability_bench.py makes the paper-scale dump.) Nice it on a shared machine; user
# seconds are the steadier figure there.
set -u
bins=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do bins+=("$(realpath "$1")"); shift; done
[ $# -gt 0 ] && shift
dumps=("$@")
if [ ${#bins[@]} -lt 1 ] || [ ${#dumps[@]} -lt 1 ]; then
  echo "usage: $0 BIN [BIN...] -- DUMP [DUMP...]" >&2
  exit 2
fi
work=$(mktemp -d -t contrast_cost.XXXXXX)
trap 'rm -rf "$work"' EXIT
status=0
for dump in "${dumps[@]}"; do
  dump=$(realpath "$dump")
  for command in separability pairwise; do
    first_user=""
    for i in "${!bins[@]}"; do
      dir=$work/$i
      rm -rf "$dir" && mkdir -p "$dir"
      (cd "$dir" && /usr/bin/time -f "%e %U" -o time.txt "${bins[$i]}" "$command" "$dump" --permutations 5 -o out >/dev/null 2>err.txt)
      read -r wall user <"$dir/time.txt"
      [ -z "$first_user" ] && first_user=$user
      ratio=$(awk -v u="$user" -v f="$first_user" 'BEGIN { printf "%.2f", u / f }')
      same=""
      if [ "$i" -ge 2 ]; then
        same="outputs identical to binary 1"
        for f in "$work/1"/out*; do
          cmp -s "$f" "$dir/$(basename "$f")" || { same="OUTPUT DIFFERS: $(basename "$f")"; status=1; }
        done
      fi
      printf '%-40s %-12s bin %d: %6.2f s wall %6.2f s user  x%s  %s\n' "$(basename "$dump")" "$command" "$i" "$wall" "$user" "$ratio" "$same"
    done
  done
done
exit $status
