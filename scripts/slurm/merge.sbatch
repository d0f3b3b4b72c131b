#!/bin/sh
# The merge after every range task of submit.sh's array succeeded (--dependency=afterok):
# `tristim merge` checks that the parts are ranges of one render that do not overlap, and their
# weighted mean equals the single render of [0, TOTAL) to 1 ulp per channel.
#
# Environment: TRISTIM, DIR, TASKS, OUT.
#SBATCH --job-name=tristim-merge
set -eu
: "${TRISTIM:?}" "${DIR:?}" "${TASKS:?}" "${OUT:?}"
parts=""
i=0
while [ "$i" -lt "$TASKS" ]; do
    parts="$parts $DIR/part_$i.exr"
    i=$((i + 1))
done
# shellcheck disable=SC2086
exec "$TRISTIM" merge "$OUT" $parts
