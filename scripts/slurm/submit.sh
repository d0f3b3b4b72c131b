#!/bin/sh
# Submit a reference render to Slurm: an array of TASKS range tasks (range.sbatch) and a merge
# job that runs once every task has succeeded (merge.sbatch). Prints "ARRAY_ID MERGE_ID".
#
#   scripts/slurm/submit.sh SCENE OUT.exr TOTAL TASKS [pt|ppm] [render options...]
#
# TOTAL is samples per pixel (pt) or passes (ppm; the global radius schedule is added). Parts,
# checkpoints and Slurm's logs go to OUT.exr.parts/. Environment: TRISTIM (default: bin/tristim
# of this checkout), CHECKPOINT_EVERY (60), SBATCH_ARGS (e.g. "-p batch -c 8 -t 4:00:00").
set -eu
if [ $# -lt 4 ]; then
    sed -n '2,10p' "$0" >&2
    exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
scene=$(realpath "$1")
out=$(realpath -m "$2")
total=$3
tasks=$4
shift 4
integrator=pt
if [ $# -gt 0 ] && { [ "$1" = pt ] || [ "$1" = ppm ]; }; then
    integrator=$1
    shift
fi
args="$*"
if [ "$integrator" = ppm ]; then
    args="--radius-schedule global $args"
fi
tristim=$(realpath "${TRISTIM:-$here/../../bin/tristim}")
dir=$out.parts
mkdir -p "$dir"
export TRISTIM="$tristim" SCENE="$scene" DIR="$dir" TOTAL="$total" TASKS="$tasks" OUT="$out"
export INTEGRATOR="$integrator" ARGS="$args" CHECKPOINT_EVERY="${CHECKPOINT_EVERY:-60}"
# shellcheck disable=SC2086  # SBATCH_ARGS is a list of options
array=$(sbatch --parsable ${SBATCH_ARGS:-} --array=0-$((tasks - 1)) --export=ALL \
    -o "$dir/slurm-%A_%a.out" "$here/range.sbatch")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_ARGS:-} --dependency=afterok:"$array" --export=ALL \
    -o "$dir/slurm-merge-%j.out" "$here/merge.sbatch")
merge=${merge%%;*}
echo "$array $merge"
