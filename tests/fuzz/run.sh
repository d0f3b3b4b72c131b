#!/bin/sh
# run.sh: drive the libFuzzer targets built by `make fuzz-build` (build/fuzz/fuzz_<name>).
#
#   sh tests/fuzz/run.sh SECONDS NAME...   fuzz each target for SECONDS, one after another (one
#                                          core), then print executions, coverage and crashes
#   sh tests/fuzz/run.sh merge NAME...     minimize seeds + committed corpus + found inputs into
#                                          a fresh tests/fuzz/corpus/NAME (libFuzzer -merge=1)
#
# Fuzzing reads tests/fuzz/corpus/NAME (and the inputs that once crashed, tests/fuzz/regress/NAME,
# which merges leave alone) and writes new inputs to build/fuzz/found/NAME, crash,
# leak and timeout inputs to build/fuzz/crashes/NAME/, its log to build/fuzz/logs/NAME.log.
# Runs from the repository root. Exits 1 when any target found something.
set -u

# The seed files of each target (one line per target; what `merge` starts a corpus from).
seeds() {
    case $1 in
    scene) ls tests/data/*.yaml tests/scenes/*.yaml scenes/*.yaml ;;
    table) ls tests/scenes/data/*.csv tests/data/*.csv cmf/illuminant_*.csv cmf/sellmeier.csv ;;
    exr) ls build/fuzz/seed-exr/*.exr 2>/dev/null ;;
    checkpoint) ls build/fuzz/seed-checkpoint/*.state 2>/dev/null ;;
    mesh) ls tests/data/meshes/* tests/data/empty.ply tests/scenes/models/*.ply \
             scenes/models/polyhedron.ply ;;
    esac
}

# Checkpoint seeds are generated: a pt and a ppm render's checkpoints (refused by the fuzz
# binary's identity, another build, until mutations reach the section walk).
make_checkpoint_seeds() {
    dir=build/fuzz/seed-checkpoint
    mkdir -p "$dir"
    [ -x bin/tristim ] || { echo "run.sh: build bin/tristim first (make)" >&2; return 1; }
    bin/tristim render tests/scenes/loader_minimal.yaml --resolution 4x3 --spp 2 \
        --checkpoint "$dir/pt.state" -o "$dir/pt.exr" >/dev/null 2>&1 &&
    bin/tristim render tests/scenes/loader_minimal.yaml --integrator ppm --resolution 4x3 \
        --passes 2 --photons 64 --checkpoint "$dir/ppm.state" -o "$dir/ppm.exr" >/dev/null 2>&1
}

# EXR seeds are generated: small renders of both integrators, and a merge of two pt renders
# with different seeds (merge refuses renders with other options, another integrator too).
make_exr_seeds() {
    dir=build/fuzz/seed-exr
    mkdir -p "$dir"
    [ -x bin/tristim ] || { echo "run.sh: build bin/tristim first (make)" >&2; return 1; }
    for seed in 2 3; do
        bin/tristim render tests/scenes/loader_minimal.yaml --resolution 4x3 --spp 1 \
            --seed $seed -o "$dir/pt$seed.exr" >/dev/null 2>&1 || return 1
    done
    bin/tristim render tests/scenes/loader_minimal.yaml --integrator ppm --resolution 4x3 \
        --passes 2 --photons 64 -o "$dir/ppm.exr" >/dev/null 2>&1 &&
    bin/tristim render tests/scenes/loader_minimal.yaml --resolution 1x1 --spp 1 \
        --wavelengths spectral:4 -o "$dir/one.exr" >/dev/null 2>&1 &&
    bin/tristim merge "$dir/merged.exr" "$dir/pt2.exr" "$dir/pt3.exr" >/dev/null 2>&1 ||
        { echo "run.sh: cannot render or merge the EXR seeds" >&2; return 1; }
}

if [ "$#" -lt 2 ]; then
    echo "usage: sh tests/fuzz/run.sh SECONDS|merge NAME..." >&2
    exit 2
fi
mode=$1
shift
status=0

if [ "$mode" = merge ]; then
    for t in "$@"; do
        [ "$t" = exr ] && { make_exr_seeds || exit 1; }
        [ "$t" = checkpoint ] && { make_checkpoint_seeds || exit 1; }
        seed=build/fuzz/seed/$t
        fresh=build/fuzz/merged/$t
        rm -rf "$seed" "$fresh"
        mkdir -p "$seed" "$fresh" "tests/fuzz/corpus/$t" "build/fuzz/found/$t"
        for f in $(seeds "$t"); do
            cp "$f" "$seed/$(echo "$f" | tr / _)"
        done
        build/fuzz/fuzz_$t -merge=1 "$fresh" "tests/fuzz/corpus/$t" "$seed" "build/fuzz/found/$t" \
            >"build/fuzz/merged/$t.log" 2>&1 || { echo "merge $t failed" >&2; exit 1; }
        rm -rf "tests/fuzz/corpus/$t"
        mv "$fresh" "tests/fuzz/corpus/$t"
        echo "corpus $t: $(ls "tests/fuzz/corpus/$t" | wc -l) files," \
             "$(du -sk "tests/fuzz/corpus/$t" | cut -f1) KiB"
    done
    exit 0
fi

# The inputs are written to a file per execution: on tmpfs that costs microseconds, on the
# build disk up to a millisecond.
if [ -z "${TRISTIM_FUZZ_SCRATCH:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then
    TRISTIM_FUZZ_SCRATCH=/dev/shm/tristim-fuzz-$$
    export TRISTIM_FUZZ_SCRATCH
    trap 'rm -rf "$TRISTIM_FUZZ_SCRATCH"' EXIT
fi
# Leaks inside Assimp are suppressed by name (tests/lsan.supp), which needs the slow unwinder.
export LSAN_OPTIONS=suppressions=tests/lsan.supp:print_suppressions=0

summary=build/fuzz/summary.txt
mkdir -p build/fuzz/logs
printf '%-8s %12s %8s %8s %8s %8s\n' target executions exec/s cov ft crashes >"$summary"
for t in "$@"; do
    found=build/fuzz/found/$t
    crashes=build/fuzz/crashes/$t
    log=build/fuzz/logs/$t.log
    mkdir -p "$found" "$crashes" "tests/fuzz/corpus/$t"
    before=$(ls "$crashes" | wc -l)
    echo "fuzz $t: $mode s"
    unwind=1
    [ "$t" = mesh ] && unwind=0
    ASAN_OPTIONS=fast_unwind_on_malloc=$unwind \
    build/fuzz/fuzz_$t -max_total_time="$mode" -print_final_stats=1 -timeout=10 \
        -rss_limit_mb=2048 -artifact_prefix="$crashes/" "$found" "tests/fuzz/corpus/$t" \
        $(ls -d "tests/fuzz/regress/$t" 2>/dev/null) \
        >"$log" 2>&1 || status=1
    after=$(ls "$crashes" | wc -l)
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
    ft=$(grep -o 'ft: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
    printf '%-8s %12s %8s %8s %8s %8s\n' "$t" "${execs:-?}" "${rate:-?}" "${cov:-?}" \
        "${ft:-?}" "$((after - before))" >>"$summary"
    [ "$after" -gt "$before" ] && status=1
done
cat "$summary"
exit $status
