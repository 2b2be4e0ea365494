#!/usr/bin/env bash
# Probecut builds (two or more, to compare) on one probe, interleaved run by run (so that a
# machine whose speed drifts slows them alike): each run's `convert PROBE -n N
# --no-check` total, decode and cut times as the CLI prints them, then their medians.
#
#   scripts/compare-builds.sh PROBE N RUNS BIN [BIN...]
#
# Example: build the older tree into another target directory, then
#   scripts/compare-builds.sh ../shared/probes/nv_default_studio_latlong.hdr 256 21 \
#       /tmp/old/release/probecut target/release/probecut
set -euo pipefail
source "$(dirname "$0")/timing.sh"
usage() { sed -n '2,10p' "$0" >&2; exit 2; }
[[ $# -ge 4 ]] || usage
probe="$1" n="$2" runs="$3"
[[ "$runs" =~ ^[1-9][0-9]*$ ]] || { echo "RUNS must be a positive integer, not '$runs'" >&2; usage; }
shift 3
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for _ in $(seq "$runs"); do
    for k in $(seq $#); do
        bin="${!k}"
        if ! line="$("$bin" convert "$probe" -n "$n" --no-check --out-dir "$out/o" 2>&1)"; then
            echo "failed: $bin convert $probe -n $n --no-check:" >&2
            echo "$line" >&2
            exit 1
        fi
        # "... 150.9 ms (decode 26.7 ms, cut 121.7 ms) -> ..."
        times="$(grep -oE '[0-9.]+ ms \(decode [0-9.]+ ms, cut [0-9.]+ ms\)' <<<"$line" | tr -d '(),' | awk '{ print $1, $4, $7 }')" || true
        [[ -n "$times" ]] || { echo "no 'N ms (decode N ms, cut N ms)' in $bin's output:" >&2; echo "$line" >&2; exit 1; }
        echo "$times" >>"$out/$k"
    done
done
# The median of column C of file F.
column() { awk -v c="$2" '{ print $c }' "$1" | median; }
for k in $(seq $#); do
    printf "%s: total %.1f ms, decode %.1f ms, cut %.1f ms (medians of %d)\n" \
        "${!k}" "$(column "$out/$k" 1)" "$(column "$out/$k" 2)" "$(column "$out/$k" 3)" "$(wc -l <"$out/$k")"
done
