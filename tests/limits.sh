#!/bin/sh
# limits.sh: renders that ask for more memory than the process may have fail cleanly: exit
# status 1, an "out of memory" message, no output file and no temporary left next to it.
#
#   sh tests/limits.sh BINARY      (make test runs it with bin/tristim, the release build:
#                                   AddressSanitizer's shadow memory does not fit under ulimit -v)
#
# Each case runs in a subshell under `ulimit -v` (virtual memory, KiB) and `timeout`, from the
# repository root; outputs go to build/tests/tmp/limits/. Exits 1 when any case fails.
set -u
bin=${1:-bin/tristim}
dir=build/tests/tmp/limits
rm -rf "$dir"
mkdir -p "$dir/out"
failed=0

# expect_oom NAME KIB COMMAND...: COMMAND (given -o $dir/out/NAME.exr) must exit 1 under a
# KIB-KiB limit, say "out of memory" and leave $dir/out empty.
expect_oom() {
    name=$1
    kib=$2
    shift 2
    (ulimit -v "$kib" && exec timeout 120 "$@" -o "$dir/out/$name.exr" --quiet) \
        >"$dir/$name.log" 2>&1
    rc=$?
    leftover=$(ls -A "$dir/out")
    if [ "$rc" -ne 1 ] || ! grep -q "out of memory" "$dir/$name.log" || [ -n "$leftover" ]; then
        echo "limits: $name: expected exit 1, 'out of memory' and no output; got exit $rc," \
             "output '$leftover':"
        sed 's/^/    /' "$dir/$name.log"
        failed=1
        rm -rf "$dir/out"/* "$dir/out"/.[!.]* 2>/dev/null
    else
        echo "limits: $name: $(head -n 1 "$dir/$name.log")"
    fi
}

tiny=tests/scenes/loader_minimal.yaml
big="$dir/big.yaml"
# The largest resolution the options accept (2^27 pixels), asked for by the scene this time.
printf '%s\n' 'camera:' '  location: [0, 1, -3.5]' '  look_at: [0, 1, 0]' \
    '  resolution: [32768, 4096]' >"$big"

# The output image (3 floats a pixel, 1.6 GB), allocated first, does not fit in 1 GB.
expect_oom pt_image 1000000 "$bin" render "$tiny" --resolution 32768x4096 --spp 1
expect_oom scene_image 1000000 "$bin" render "$big" --spp 1
# The image fits in 4.5 GB, pt's film (3 doubles a pixel, 3.2 GB) beside it does not: the
# render fails before it starts.
expect_oom pt_film 4500000 "$bin" render "$tiny" --resolution 32768x4096 --spp 1
# The image fits in 6 GB, photon mapping's hit points (108 bytes a pixel) do not.
expect_oom ppm_hit_points 6000000 "$bin" render "$tiny" --resolution 32768x4096 \
    --integrator ppm --passes 1 --photons 100
# Photon records do not grow with the photons per pass (both indexes work in batches), but a
# batch of the photon index is never under 8 chunks of 4 096 photons: with spectral:64 (264-byte
# records) that is about 360 MB of records and their cell-ordered copy, which 300 MB cannot hold
# (fails storing the records) and 450 MB cannot either (fails at the copy); 600 MB fits. One
# malloc arena: each thread's own arena reserves 64 MB of address space when that thread first
# allocates, which would move such boundaries from run to run.
expect_oom ppm_photons 300000 env MALLOC_ARENA_MAX=1 "$bin" render scenes/cornell.yaml \
    --resolution 8x8 --integrator ppm --passes 1 --photons 40000 --wavelengths spectral:64 \
    --ppm-index photons
expect_oom ppm_lookup 450000 env MALLOC_ARENA_MAX=1 "$bin" render scenes/cornell.yaml \
    --resolution 8x8 --integrator ppm --passes 1 --photons 40000 --wavelengths spectral:64 \
    --ppm-index photons

exit $failed
