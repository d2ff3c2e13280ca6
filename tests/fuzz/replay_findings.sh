#!/usr/bin/env bash
# Replays fuzzer findings (HDF5 file images) against the release binary, as a user would run it:
# `inspect` and `separability` on each file, default options. Prints one line per run and a
# count per outcome; an in-process crash is a death by signal (exit >= 128) or a hang (no exit
# within the timeout). Exit status 1 if any run crashed, hung, failed internally (exit 3), or
# printed more than one line on stderr (inspect: a line per problem, each "wam-separability: ...").
# usage: tests/fuzz/replay_findings.sh CLI FILE_OR_DIR... [--timeout S]
set -u
cli=$1
shift
timeout_s=120
files=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --timeout) timeout_s=$2; shift 2 ;;
    *) if [[ -d $1 ]]; then for f in "$1"/*; do [[ -f $f ]] && files+=("$f"); done; else files+=("$1"); fi; shift ;;
  esac
done
declare -A outcomes=()
bad=0
err=$(mktemp)
trap 'rm -f "$err"' EXIT
for file in "${files[@]}"; do
  for command in inspect separability; do
    timeout -s KILL "$timeout_s" "$cli" "$command" "$file" </dev/null >/dev/null 2>"$err"
    rc=$?
    lines=$(wc -l <"$err")
    case $rc in
      0) outcome="exit 0" ;;
      1) outcome="exit 1 (clean error)" ;;
      5) outcome="exit 5 (contained)" ;;
      137) outcome="hang (killed after ${timeout_s} s)"; bad=1 ;;
      *) if ((rc > 128)); then outcome="crash (signal $((rc - 128)))"; else outcome="exit $rc"; fi; bad=1 ;;
    esac
    if ((rc == 0 || rc == 1 || rc == 5)) && ((lines > 1)); then
      outcome="$outcome, $lines stderr lines"
      [[ $command == inspect ]] && ! grep -qv '^wam-separability: ' "$err" || bad=1
    fi
    outcomes["$command: $outcome"]=$((${outcomes["$command: $outcome"]:-0} + 1))
    printf '%-13s %-32s %s | %s\n' "$command" "$(basename "$file")" "$outcome" "$(head -c 200 "$err" | head -n 1)"
  done
done
echo "--- ${#files[@]} files"
for key in "${!outcomes[@]}"; do printf '%6d  %s\n' "${outcomes[$key]}" "$key"; done | sort -k2
exit $bad
