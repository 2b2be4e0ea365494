#!/bin/bash
# The default partition against median cut alone: interleaved cold runs of
# `probecut convert PROBE -n N --no-check` (N = 64, 256), the summary line's decode + cut,
# median of R (default 9). Usage: scripts/time-default.sh PROBE... (build --release first).
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
B="${CARGO_TARGET_DIR:-$root/target}/release/probecut"; R=${R:-9}
out="$(mktemp -d)"; trap 'rm -rf "$out"' EXIT
med() { sort -n | awk '{a[NR]=$0} END{print a[int((NR+1)/2)]}'; }
for p in "$@"; do for n in 64 256; do
  : > "$out/old"; : > "$out/new"
  for i in $(seq $R); do
    $B convert $p -n $n --no-check --out-dir "$out" --method median-cut --horizon off --seam off --lloyd 0 2>&1 | head -1 | sed -E 's/.*decode ([0-9.]+) ms, cut ([0-9.]+) ms.*/\1 \2/' | awk '{print $1+$2, $1, $2}' >> "$out/old"
    $B convert $p -n $n --no-check --out-dir "$out" 2>&1 | head -1 | sed -E 's/.*decode ([0-9.]+) ms, cut ([0-9.]+) ms.*/\1 \2/' | awk '{print $1+$2, $1, $2}' >> "$out/new"
  done
  o=$(cut -d' ' -f1 "$out/old" | med); nw=$(cut -d' ' -f1 "$out/new" | med)
  oc=$(cut -d' ' -f3 "$out/old" | med); nc=$(cut -d' ' -f3 "$out/new" | med)
  echo "$(basename $p) n=$n: median-cut decode+cut $o ms (cut $oc), default $nw ms (cut $nc), ratio $(echo "scale=2; $nw/$o" | bc)"
done; done
uptime
