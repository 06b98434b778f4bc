#!/bin/bash
# Submits a sharded `parallax display` run to Slurm: a render array of N tasks, an optimize
# array of N tasks that starts once every render task succeeded, and a merge job after it.
#
#   deploy/slurm/submit.sh N SCENE OUT [display options] [-- sbatch options]
#
# Prints the three job ids, one per line (render, optimize, merge). OUT must be on a
# filesystem every node sees. Options after `--` go to every sbatch call (partition, time,
# --cpus-per-task, ...).
set -euo pipefail

n=${1:?usage: submit.sh N SCENE OUT [display options] [-- sbatch options]}
scene=${2:?missing SCENE}
out=${3:?missing OUT}
shift 3
display=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
    display+=("$1")
    shift
done
[ $# -gt 0 ] && shift
sbatch_opts=("$@")

here=$(cd "$(dirname "$0")" && pwd)
script="$here/display.sbatch"
last=$((n - 1))
render=$(sbatch --parsable "${sbatch_opts[@]}" --array="0-$last" \
    "$script" render "$scene" "$out" "${display[@]}")
optimize=$(sbatch --parsable "${sbatch_opts[@]}" --array="0-$last" \
    --dependency="afterok:${render%%;*}" "$script" optimize "$scene" "$out" "${display[@]}")
merge=$(sbatch --parsable "${sbatch_opts[@]}" --output=%x-%j.out \
    --dependency="afterok:${optimize%%;*}" "$script" merge "$scene" "$out" "${display[@]}")
echo "${render%%;*}"
echo "${optimize%%;*}"
echo "${merge%%;*}"
