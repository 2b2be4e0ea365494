#!/usr/bin/env bash
# Regenerate the debug overlays shown in docs/overlays.md (64 lights each).
#
#   scripts/make-overlays.sh [PROBES_DIR]
#
# PROBES_DIR defaults to ../shared/probes beside the checkout (where the
# research-use probes live; see probes/README.md). Respects CARGO_TARGET_DIR.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
probes="${1:-$root/../shared/probes}"
out="$root/docs/overlays"
n=64

cargo build --release --quiet --manifest-path "$root/Cargo.toml"
bin="${CARGO_TARGET_DIR:-$root/target}/release/probecut"
mkdir -p "$out"

# name, extra flags: the 1024 px lat-long maps stay at their own size, the 3000 px
# studio is box-filtered down to 1024, the 640 px angular beach stays angular.
# These show Debevec's median-cut regions (every refinement off); the last one
# shows the default's Lloyd cells.
lights="$(mktemp -d)"
trap 'rm -rf "$lights"' EXIT
median=(--method median-cut --horizon off --seam off --lloyd 0)
while read -r name file flags; do
    # shellcheck disable=SC2086
    "$bin" convert "$probes/$name.hdr" -n "$n" --no-check --out-dir "$lights" --overlay "$out/$file.png" $flags
done <<LIST
quarry_01_latlong quarry_01_latlong-$n ${median[*]}
royal_esplanade_latlong royal_esplanade_latlong-$n ${median[*]}
beach_angular beach_angular-$n ${median[*]}
nv_default_studio_latlong nv_default_studio_latlong-$n --overlay-width 1024 ${median[*]}
quarry_01_latlong quarry_01_latlong-$n-cells
LIST

ls -l "$out"
