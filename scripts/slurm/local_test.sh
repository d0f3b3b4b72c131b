#!/bin/sh
# Start a one-node Slurm cluster on this machine (Debian's slurm-wlm and munge), run a 4-task
# array of a pt reference and one of a ppm reference (global radius) with their dependent
# merges through submit.sh, requeue one running task half-way, and check each merged image
# against a local single run: at most 1 ulp per channel.
#
#   sudo scripts/slurm/local_test.sh [WORKDIR]      (or: make slurm-check)
#
# Needs root (daemons, /etc/slurm) and apt (make deps-slurm). Not part of `make test`. An
# existing /etc/slurm/slurm.conf is kept aside and put back afterwards. WORKDIR defaults to
# out/slurm-test.
#
# The set-up (Debian 12: slurm-wlm 22.05, munge 0.5): a munge key (/etc/munge/munge.key, made
# by mungekey when missing) and munged running as user munge, checked with `munge -n | unmunge`;
# a minimal slurm.conf (slurm.conf(5)) naming this host as controller and only node with all
# its CPUs, cons_tres selection by core, and proctrack/linuxproc with task/none, which need no
# cgroups; then slurmctld and slurmd, and a wait until sinfo shows the node idle.
#
# Clean-up: on every exit (success, failure, Ctrl-C, SIGTERM) it cancels the jobs it submitted,
# stops the daemons it started (by the pid each wrote, SIGKILL after 10 s) and removes the
# one directory, under /var/tmp, that holds everything they write (pid files, job state,
# spool), so no stale pid file or job state outlives a run.
set -eu
cd "$(dirname "$0")/../.."
root=$(pwd)
work=$(realpath -m "${1:-out/slurm-test}")
start=$(date +%s)
if [ "$(id -u)" -ne 0 ]; then
    echo "local_test.sh: needs root (it starts munged, slurmctld and slurmd)" >&2
    exit 2
fi
make --no-print-directory deps-slurm
nice -n 19 make --no-print-directory -j2 all >/dev/null

host=$(hostname -s)
cpus=$(nproc)
conf=/etc/slurm/slurm.conf
state=""         # the daemons' directory (pid files, job state, spool)
daemons=""       # "PID:PIDFILE" of each daemon this run started, the latest first
jobs=""          # the jobs this run submitted
made_run_munge=""

# Record the daemon that writes PIDFILE, once it has (up to 10 s).
started() {
    for _ in $(seq 1 100); do
        if [ -s "$1" ]; then
            daemons="$(cat "$1"):$1 $daemons"
            return 0
        fi
        sleep 0.1
    done
    echo "local_test.sh: the daemon of $1 did not start" >&2
    return 1
}

stop_daemon() {   # PID PIDFILE
    kill "$1" 2>/dev/null
    for _ in $(seq 1 100); do
        kill -0 "$1" 2>/dev/null || break
        sleep 0.1
    done
    kill -KILL "$1" 2>/dev/null
    rm -f "$2"   # a daemon that dropped its privileges cannot remove it itself
}

cleanup() {
    status=$?
    set +e
    trap '' INT TERM
    if [ -n "$jobs" ]; then
        # shellcheck disable=SC2086  # a list of job ids
        scancel $jobs 2>/dev/null
        ids=$(echo $jobs | tr ' ' ,)
        for _ in $(seq 1 300); do   # until their steps have stopped
            squeue -h -j "$ids" 2>/dev/null | grep -q . || break
            sleep 0.1
        done
    fi
    for daemon in $daemons; do
        stop_daemon "${daemon%%:*}" "${daemon#*:}"
    done
    if [ -n "$state" ]; then
        rm -rf "$state"
    fi
    if [ -n "$made_run_munge" ]; then
        rmdir /run/munge 2>/dev/null
    fi
    if [ -f "$conf.before-tristim" ]; then
        mv "$conf.before-tristim" "$conf"
    elif [ -f "$conf" ] && grep -q '^# written by tristim' "$conf"; then
        rm -f "$conf"
    fi
    exit "$status"
}
# INT and TERM exit through the EXIT trap, so the clean-up runs once, with the status.
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

echo "== single-node Slurm on $host ($cpus CPUs)"
state=$(mktemp -d /var/tmp/tristim-slurm.XXXXXX)
chmod 755 "$state"
mkdir "$state/slurmctld" "$state/slurmd"
chown slurm:slurm "$state/slurmctld"
mkdir -p /etc/slurm
if [ ! -d /run/munge ]; then
    mkdir /run/munge
    chown munge:munge /run/munge
    made_run_munge=1
fi
if [ ! -s /etc/munge/munge.key ]; then
    mungekey --create --keyfile /etc/munge/munge.key
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
fi
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    pidfile=/run/munge/munged.pid
    if [ -f "$pidfile" ] && ! kill -0 "$(cat "$pidfile")" 2>/dev/null; then
        rm -f "$pidfile"   # stale: started() must read the new munged's pid
    fi
    su -s /bin/sh munge -c munged
    started "$pidfile"
fi
munge -n | unmunge | grep -q Success
if [ -f "$conf" ] && ! grep -q '^# written by tristim' "$conf"; then
    mv "$conf" "$conf.before-tristim"
fi
cat > "$conf" <<CONF
# written by tristim's scripts/slurm/local_test.sh (removed when it ends)
ClusterName=local
SlurmctldHost=$host
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
StateSaveLocation=$state/slurmctld
SlurmdSpoolDir=$state/slurmd
SlurmUser=slurm
ReturnToService=2
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld
started "$state/slurmctld.pid"
# The machine may be shared: jobs inherit slurmd's niceness.
nice -n 19 slurmd
started "$state/slurmd.pid"
for _ in $(seq 1 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -q idle; then
        break
    fi
    sleep 1
done
sinfo

wait_job() {   # until job $1 (and every task of it) has left the queue
    while squeue -h -j "$1" 2>/dev/null | grep -q .; do
        sleep 1
    done
}

# Check one reference: NAME TOTAL INTEGRATOR ARGS...
check() {
    name=$1
    total=$2
    integrator=$3
    shift 3
    out=$work/$name.exr
    rm -rf "$out" "$out.parts" "$work/$name-local.exr"
    echo "== $name: $integrator, [0, $total) in 4 ranges as a Slurm array, then a merge"
    t0=$(date +%s)
    ids=$(CHECKPOINT_EVERY=0 SBATCH_ARGS="-c 1" scripts/slurm/submit.sh scenes/cornell.yaml \
        "$out" "$total" 4 "$integrator" "$@")
    array=${ids% *}
    merge=${ids#* }
    jobs="$jobs $array $merge"
    echo "array job $array, merge job $merge (afterok:$array)"
    # Requeue task 1 once it has saved a checkpoint: it must resume from it.
    for _ in $(seq 1 600); do
        if [ -f "$out.parts/part_1.state" ] || [ -f "$out.parts/part_1.done" ]; then
            break
        fi
        sleep 0.1
    done
    if [ -f "$out.parts/part_1.state" ] && [ ! -f "$out.parts/part_1.done" ]; then
        scontrol requeue "${array}_1" &&
            echo "requeued task ${array}_1 while it ran (Slurm holds it about 2 minutes)"
    fi
    wait_job "$array"
    wait_job "$merge"
    t1=$(date +%s)
    cat "$out.parts"/slurm-*.out
    for job in "$array" "$merge"; do
        scontrol -o show job "$job" | awk '{ line = ""
            for (i = 1; i <= NF; i++) {
                if ($i ~ /^(JobId|ArrayTaskId|JobName|JobState|Restarts|ExitCode|RunTime)=/) {
                    line = line " " $i
                }
            }
            print " " line }'
    done
    if [ ! -f "$out" ]; then
        echo "FAIL: $name: no merged image" >&2
        exit 1
    fi
    echo "slurm: $((t1 - t0)) s for the array and the merge"
    extra="$*"
    if [ "$integrator" = ppm ]; then
        extra="--radius-schedule global $extra"
        range="--passes $total"
    else
        range="--spp $total"
    fi
    # shellcheck disable=SC2086
    nice -n 19 bin/tristim render scenes/cornell.yaml --integrator "$integrator" $range $extra \
        --quiet -o "$work/$name-local.exr"
    ulps=$(bin/tristim compare "$out" "$work/$name-local.exr" --json |
        sed -n 's/.*"max_ulps": \([0-9]*\).*/\1/p')
    echo "$name: merged Slurm array against the local single run: $ulps ulp at most"
    if [ "$ulps" -gt 1 ]; then
        echo "FAIL: $name: $ulps ulp" >&2
        exit 1
    fi
}

mkdir -p "$work"
check pt 64 pt --resolution 80x60
check ppm 16 ppm --resolution 48x36 --photons 20000
echo "== all good in $(($(date +%s) - start)) s"
