# Shared by the timing scripts (bench-vs-decode.sh, compare-builds.sh, interleave.sh):
# source it, do not run it.

export LC_ALL=C # EPOCHREALTIME (and awk's numbers) with a decimal point

# Wall time of one command in milliseconds, to a tenth (bash's microsecond clock);
# its output is discarded, and a failure ends the calling script.
time_ms() {
    local start=$EPOCHREALTIME
    "$@" >/dev/null 2>&1 || { echo "failed: $*" >&2; exit 1; }
    local end=$EPOCHREALTIME
    local us=$(( ${end/./} - ${start/./} ))
    echo "$(( us / 1000 )).$(( us % 1000 / 100 ))"
}

# The median of the numbers on stdin, one a line (the mean of the middle two for an
# even count).
median() {
    sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}
