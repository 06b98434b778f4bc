#!/bin/bash
# Runs every stage of an N-shard display run on this machine, one task after another, and
# prints each task's wall time and peak memory (GNU time), then each stage's total: the
# figures that size N for a cluster (README.md, "How large N").
#
#   deploy/slurm/time-stages.sh N SCENE OUT [display options]
#
# PARALLAX names the program (default: parallax on PATH). OUT is emptied first.
set -euo pipefail

n=${1:?usage: time-stages.sh N SCENE OUT [display options]}
scene=${2:?missing SCENE}
out=${3:?missing OUT}
shift 3
parallax=${PARALLAX:-parallax}
[ -x /usr/bin/time ] || { echo "time-stages.sh: needs GNU time (/usr/bin/time)" >&2; exit 2; }
rm -rf "$out"

now() { date +%s.%N; }
stage() {
    local name=$1 start
    shift
    start=$(now)
    "$@"
    awk -v s="$start" -v e="$(now)" -v n="$name" 'BEGIN { printf "%s total %.1f s\n", n, e - s }'
}
tasks() {
    local name=$1 k
    shift
    for k in $(seq 0 $((n - 1))); do
        /usr/bin/time -f "$name $k/$n %e s %M KB" \
            "$parallax" display "$scene" -o "$out" --quiet "$@" --stage "$name" --shard "$k/$n"
    done
}
stage render tasks render "$@"
stage optimize tasks optimize "$@"
stage merge /usr/bin/time -f "merge %e s %M KB" \
    "$parallax" display "$scene" -o "$out" --quiet "$@" --stage merge
