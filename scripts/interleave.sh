#!/usr/bin/env bash
# Whole commands timed against each other, interleaved run by run (each command in
# turn, RUNS times, so that a machine whose speed drifts slows them alike): the
# median wall time of each, in milliseconds (a subshell's start, about a millisecond,
# included). Each command is shell code (it may set variables, chain or loop); its
# output is discarded, and a failing command stops the script.
#
#   scripts/interleave.sh RUNS COMMAND [COMMAND...]
#
# Example: the shared probes in one command and in separate processes, for two builds:
#   one="convert ../shared/probes -n 64 --no-check --out-dir /tmp/o"
#   each='for f in ../shared/probes/*.{hdr,exr,pfm}; do $B convert $f -n 64 --no-check --out-dir /tmp/o || exit 1; done'
#   scripts/interleave.sh 21 "OLD $one" "NEW $one" "B=OLD; $each" "B=NEW; $each"
set -euo pipefail
source "$(dirname "$0")/timing.sh"
usage() { sed -n '2,14p' "$0" >&2; exit 2; }
[[ $# -ge 2 ]] || usage
runs="$1"
shift
[[ "$runs" =~ ^[1-9][0-9]*$ ]] || { echo "RUNS must be a positive integer, not '$runs'" >&2; usage; }
times="$(mktemp -d)"
trap 'rm -rf "$times"' EXIT
# A command's shell code in a subshell of its own, so that it cannot change this script's variables.
run() { (eval "$1"); }
for _ in $(seq "$runs"); do
    for k in $(seq $#); do
        time_ms run "${!k}" >>"$times/$k"
    done
done
for k in $(seq $#); do
    printf "%9.1f ms  %s (median of %d)\n" "$(median <"$times/$k")" "${!k}" "$runs"
done
