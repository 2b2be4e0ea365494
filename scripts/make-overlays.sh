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
while read -r name flags; do
    # shellcheck disable=SC2086
    "$bin" overlay "$probes/$name.hdr" -n "$n" -o "$out/$name-$n.png" $flags
done <<'LIST'
quarry_01_latlong
royal_esplanade_latlong
beach_angular
nv_default_studio_latlong --overlay-width 1024
LIST

ls -l "$out"
