#!/usr/bin/env bash
# The whole conversion against decoding alone (issue 15's yardstick): for each probe,
# `probecut convert PROBE -n N --no-check` and two decode-only single-threaded C
# processes on the same file: stb_image's `stbi_loadf` (the issue's reference;
# benches/stb_decode.c against Debian's libstb-dev: `apt-get install libstb-dev`)
# and our own tighter RGBE decoder (benches/rgbe_decode.c), both built here with
# gcc -O2; interleaved, each a fresh (cold) process, RUNS times; prints the medians
# and the ratios, and the load average before and after.
#
#   scripts/bench-vs-decode.sh [PROBES_DIR] [RUNS]
#
# PROBES_DIR defaults to ../shared/probes beside the checkout, RUNS to 11.
# Respects CARGO_TARGET_DIR. PROBECUT_BIN names the probecut binary to time instead of
# building this one, or several separated by spaces (other trees' builds: all are timed
# in the same interleaved runs); CONVERT_ARGS adds options to every convert; MEDIAN_CUT=1
# also times each binary with Debevec's median cut alone (`--method median-cut --horizon
# off --seam off --lloyd 0`), beside its default, in the same runs. Targets (issue 15):
# studio and newport <= 0.6x, quarry <= 0.75x, the angular quarry <= 1.2x.
set -euo pipefail
source "$(dirname "$0")/timing.sh"

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
probes="${1:-$root/../shared/probes}"
runs="${2:-11}"
target="${CARGO_TARGET_DIR:-$root/target}"

read -r -a bins <<<"${PROBECUT_BIN:-$target/release/probecut}"
if [[ -z "${PROBECUT_BIN:-}" ]]; then
    cargo build --release --quiet --manifest-path "$root/Cargo.toml" --bin probecut
fi
# What is timed: each binary with CONVERT_ARGS, and with median cut alone if asked.
median_cut="--method median-cut --horizon off --seam off --lloyd 0"
variants=()
for b in "${bins[@]}"; do
    variants+=("$b|${CONVERT_ARGS:-}")
    [[ "${MEDIAN_CUT:-0}" == 1 ]] && variants+=("$b|${CONVERT_ARGS:-} $median_cut")
done
mkdir -p "$target"
ref="$target/rgbe_decode"
gcc -O2 -o "$ref" "$root/benches/rgbe_decode.c" -lm
stb="$target/stb_decode"
[[ -f /usr/include/stb/stb_image.h ]] || { echo "stb_image.h not found: apt-get install libstb-dev" >&2; exit 1; }
gcc -O2 -o "$stb" "$root/benches/stb_decode.c" -lm
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

ratio() { awk -v a="$1" -v b="$2" 'BEGIN { print a / b }'; }

echo "load before: $(uptime | sed 's/.*load average/load average/')"
for k in "${!variants[@]}"; do
    echo "variant $k: ${variants[$k]%%|*} convert PROBE -n N --no-check${variants[$k]#*|}"
done
printf '%-26s %4s %3s %10s %8s %8s %8s %8s %7s\n' probe n var "convert ms" "stb ms" "/ stb" "own ms" "/ own" target
while read -r label file n goal; do
    path="$probes/$file"
    [[ -f "$path" ]] || { echo "missing probe: $path" >&2; exit 1; }
    # One file of times per command; a failing command stops the script.
    : >"$out/stb"; : >"$out/own"
    for k in "${!variants[@]}"; do : >"$out/times-$k"; done
    for _ in $(seq "$runs"); do
        time_ms "$stb" "$path" >>"$out/stb"
        time_ms "$ref" "$path" >>"$out/own"
        for k in "${!variants[@]}"; do
            # shellcheck disable=SC2086 # the variant's options are a list
            time_ms "${variants[$k]%%|*}" convert "$path" -n "$n" --no-check --out-dir "$out" ${variants[$k]#*|} >>"$out/times-$k"
        done
    done
    b="$(median <"$out/stb")"
    c="$(median <"$out/own")"
    for k in "${!variants[@]}"; do
        a="$(median <"$out/times-$k")"
        printf '%-26s %4s %3s %10s %8s %7.2fx %8s %7.2fx %6sx\n' "$label" "$n" "$k" "$a" "$b" "$(ratio "$a" "$b")" "$c" "$(ratio "$a" "$c")" "$goal"
    done
done <<'PROBES'
studio_3000x1500 nv_default_studio_latlong.hdr 256 0.6
newport_loft_1600x800 newport_loft_latlong.hdr 256 0.6
quarry_1024x512 quarry_01_latlong.hdr 64 0.75
quarry_angular_1024 quarry_01_angular_derived.hdr 64 1.2
PROBES
echo "load after: $(uptime | sed 's/.*load average/load average/')"
