#!/bin/bash
# One stage of a sharded `parallax display` run, as a Slurm job (array).
#
#   sbatch --array=0-$((N-1)) display.sbatch render   SCENE OUT [display options]
#   sbatch --array=0-$((N-1)) --dependency=afterok:R display.sbatch optimize SCENE OUT [...]
#   sbatch --dependency=afterok:O display.sbatch merge SCENE OUT [...]
#
# submit.sh does the three. Every stage must get the same SCENE, OUT and options. The shard
# is this task's place in its array: K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN,
# N = SLURM_ARRAY_TASK_COUNT. PARALLAX names the program (default: parallax on PATH); it
# must be the same file for every stage, on the shared filesystem.
#SBATCH --job-name=parallax-display
#SBATCH --ntasks=1
#SBATCH --output=%x-%A_%a.out
set -euo pipefail

stage=${1:?usage: display.sbatch render|optimize|merge SCENE OUT [display options]}
scene=${2:?missing SCENE}
out=${3:?missing OUT}
shift 3
parallax=${PARALLAX:-parallax}
threads=()
if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then
    threads=(--threads "$SLURM_CPUS_PER_TASK")
fi

case "$stage" in
render | optimize)
    if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
        echo "display.sbatch: the $stage stage runs as a job array (sbatch --array=0-N-1)" >&2
        exit 2
    fi
    k=$((SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN))
    n=$SLURM_ARRAY_TASK_COUNT
    exec "$parallax" display "$scene" -o "$out" --quiet "${threads[@]}" \
        --stage "$stage" --shard "$k/$n" "$@"
    ;;
merge)
    exec "$parallax" display "$scene" -o "$out" --quiet "${threads[@]}" --stage merge "$@"
    ;;
*)
    echo "display.sbatch: unknown stage \"$stage\" (render, optimize or merge)" >&2
    exit 2
    ;;
esac
