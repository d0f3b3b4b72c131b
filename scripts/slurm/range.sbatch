#!/bin/sh
# One range of a reference render per Slurm array task (submitted by submit.sh).
#
# Task i of TASKS renders samples (pt) or passes (ppm, global radius schedule) [first, end) of
# the one sequence, first = i * TOTAL / TASKS and end = (i + 1) * TOTAL / TASKS, into
# $DIR/part_i.exr, saving its state to $DIR/part_i.state every CHECKPOINT_EVERY seconds.
# Requeue-safe: a requeued or re-run task resumes its checkpoint, so no finished pass is lost
# and the part ends bit-identical to an uninterrupted one; a finished part ($DIR/part_i.done)
# is kept as it is. Slurm's warning signal before the time limit (--signal=B:USR1@120) makes the
# render write its image and checkpoint, and the task requeues itself to go on.
#
# Environment: TRISTIM (the binary), SCENE, DIR, TOTAL, TASKS; INTEGRATOR (pt), CHECKPOINT_EVERY
# (60), ARGS (more render options, e.g. "--wavelengths spectral:400 --resolution 640x480").
#SBATCH --job-name=tristim-range
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --signal=B:USR1@120
set -u
: "${TRISTIM:?}" "${SCENE:?}" "${DIR:?}" "${TOTAL:?}" "${TASKS:?}"
integrator=${INTEGRATOR:-pt}
every=${CHECKPOINT_EVERY:-60}
i=${SLURM_ARRAY_TASK_ID:?}
first=$((i * TOTAL / TASKS))
end=$(((i + 1) * TOTAL / TASKS))
count=$((end - first))
part=$DIR/part_$i.exr
state=$DIR/part_$i.state
if [ -f "$DIR/part_$i.done" ]; then
    echo "task $i: [$first, $end) is done already"
    exit 0
fi
if [ "$integrator" = ppm ]; then
    range="--first-pass $first --passes $count"
else
    range="--first-sample $first --spp $count"
fi
resume=""
if [ -f "$state" ]; then
    resume="--resume $state"
    echo "task $i: resuming $state"
fi
threads=""
if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then
    threads="--threads $SLURM_CPUS_PER_TASK"
fi
echo "task $i: $integrator [$first, $end) on $(hostname -s), job ${SLURM_JOB_ID:-?}"
# shellcheck disable=SC2086  # the option lists are meant to split
"$TRISTIM" render "$SCENE" --integrator "$integrator" $range ${ARGS:-} $threads --quiet \
    -o "$part" --checkpoint "$state" --checkpoint-every "$every" $resume &
child=$!
requeue=0
# USR1 (the warning before the time limit) reaches this shell only: pass it on as SIGTERM. A
# SIGTERM (scancel, requeue, preemption) reaches every process of the job, the render
# included, so it is not passed on: a second one would kill the render while it saves.
trap 'requeue=1; kill -TERM $child 2>/dev/null' USR1
trap ':' TERM INT
# A trapped signal ends `wait` early: wait until the render itself has ended.
rc=0
wait $child || rc=$?
while kill -0 $child 2>/dev/null; do
    rc=0
    wait $child || rc=$?
done
case $rc in
0|3)  # 3: the image is written, only a checkpoint save failed on the way
    rc=0
    touch "$DIR/part_$i.done"
    rm -f "$state"
    echo "task $i: [$first, $end) done"
    ;;
130|143)
    echo "task $i: stopped; its checkpoint $state holds the last whole pass"
    if [ "$requeue" = 1 ]; then
        scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
    fi
    ;;
esac
exit $rc
