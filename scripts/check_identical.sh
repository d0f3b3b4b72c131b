#!/bin/sh
# Render every shipped scene with two tristim binaries at fixed seeds and require bit-identical
# XYZ pixels: the check that a refactor changed no behaviour.
#
#   scripts/check_identical.sh OLD_TRISTIM NEW_TRISTIM [WORKDIR]
#   NEW_ARGS='--sampler random --wavelength-sequence qmc' scripts/check_identical.sh ...
#
# OLD_TRISTIM is typically a copy of bin/tristim built from the commit before the change. Each
# case renders pt and ppm at a small size in several wavelength modes; `tristim compare --json`
# of the two EXRs must report an RMSE of exactly 0 for the whole image. NEW_ARGS, when set, goes
# before the new binary's options for each case (to select the old behaviour of a changed
# default; a case that sets the same option overrides it: the last one wins). A few cases give
# the new binary alone an option the old one may lack, after the case's own (run_case_new: the
# FLANN lookup, whose image must be the old binary's hash-grid one). Prints one line per case
# and "N passed, N failed" at the end; exits 1 when any case differs.
set -u
old=$1
new=$2
work=${3:-build/identical}
mkdir -p "$work"
export TRISTIM_DATA_DIR="${TRISTIM_DATA_DIR:-$(pwd)/cmf}"

passed=0
failed=0
# run_case NAME ARGS...: both binaries render ARGS.
run_case() {
    run_case_new '' "$@"
}
# run_case_new 'NEW' NAME ARGS...: the same, the new binary also given NEW (split at spaces).
run_case_new() {
    extra=$1
    name=$2
    shift 2
    if ! "$old" render "$@" --quiet -o "$work/$name.old.exr" 2>"$work/$name.old.log" ||
       ! "$new" render ${NEW_ARGS:-} "$@" $extra --quiet -o "$work/$name.new.exr" \
           2>"$work/$name.new.log"; then
        echo "FAIL $name: a render failed (see $work/$name.*.log)"
        failed=$((failed + 1))
        return
    fi
    rmse=$("$new" compare "$work/$name.new.exr" "$work/$name.old.exr" --json |
           sed -n 's/.*"name": "all", "rect": \[[^]]*\], "pixels": [0-9]*, "rmse": \([^,]*\),.*/\1/p')
    if [ "$rmse" = "0" ]; then
        echo "ok   $name"
        passed=$((passed + 1))
    else
        echo "FAIL $name: rmse $rmse"
        failed=$((failed + 1))
    fi
}

for scene in scenes/*.yaml; do
    base=$(basename "$scene" .yaml)
    for mode in tristimulus:1 tristimulus:5 tristimulus-mis:2 hero:4 spectral:16 rgb xyz; do
        tag=$(echo "$mode" | tr ':' '_')
        run_case "${base}_pt_$tag" "$scene" --resolution 48x36 --spp 4 --seed 7 \
            --wavelengths "$mode" --threads 2
        run_case "${base}_ppm_$tag" "$scene" --integrator ppm --resolution 40x30 --passes 3 \
            --photons 20000 --seed 7 --wavelengths "$mode" --threads 2
    done
    run_case "${base}_ppm_global" "$scene" --integrator ppm --radius-schedule global \
        --resolution 40x30 --passes 3 --photons 20000 --seed 3 --threads 2
    run_case "${base}_ppm_hit_points" "$scene" --integrator ppm --ppm-index hit-points \
        --resolution 40x30 --passes 3 --photons 20000 --seed 5 --threads 2
    run_case_new '--ppm-lookup flann' "${base}_ppm_flann" "$scene" --integrator ppm \
        --ppm-index photons --resolution 40x30 --passes 3 --photons 20000 --seed 5 --threads 2
    run_case_new '--ppm-lookup flann' "${base}_ppm_hit_points_flann" "$scene" --integrator ppm \
        --ppm-index hit-points --radius-schedule global --resolution 40x30 --passes 3 \
        --photons 20000 --seed 3 --threads 2
    run_case "${base}_pt_random" "$scene" --wavelength-sequence random --resolution 40x30 \
        --spp 3 --seed 11 --threads 1 --max-depth 5 --range 400:700
    # auto: the pilot's choice is part of the image (a small image's pilot, at 64 samples).
    run_case "${base}_pt_auto" "$scene" --resolution 48x36 --spp 64 --seed 7 \
        --wavelengths auto --threads 2
    run_case "${base}_ppm_auto" "$scene" --integrator ppm --resolution 40x30 --passes 4 \
        --photons 20000 --seed 7 --wavelengths auto --threads 2
done
echo "$passed passed, $failed failed"
if [ "$failed" -ne 0 ]; then
    # Stored references (make experiments) are keyed by this number, not by the binary.
    echo "images changed: the change must add one to TRISTIM_RENDERING_VERSION (src/common.h;" \
        "docs/testing.md), unless NEW_ARGS selects an old default"
fi
[ "$failed" -eq 0 ]
