#!/usr/bin/env bash
# Peer benchmark (issue 15, item 3): the Molin roll (multiphaseInterFoam) and peer_sway
# (interFoam) in Debian's `openfoam` package (v1912), same tank, layers, motion and resolution
# as slosh's config/molin_roll.yaml and config/peer_sway.yaml. Cases are written by
# scripts/openfoam_case.py; each runs serially (one process, no MPI) and the script prints
# the CPU seconds (user + sys of the solver, blockMesh not counted) per simulated second.
# Right after each OpenFOAM run it times slosh on the same case, dx and duration the same way
# (`slosh run`, its default two threads; dt scaled with dx as `slosh bench` does; the Molin
# case with the reference's two-period ramp), and prints the ratio slosh / OpenFOAM.
#
# Usage: scripts/bench_openfoam.sh [DURATION_S]
#   DURATION_S  simulated seconds for every run (default: 10; e.g. 1 for a quick check)
# Environment:
#   CASES="molin peer_sway"   which cases      DXS="0.02 0.01"   which cell sizes (m)
#   KEEP=DIR                  keep the case directories under DIR (default: a temp dir, removed)
#   OF_MAX_CO, OF_MAX_DT      time-step control passed to the case writer (default 0.5, 0.005)
#   SLOSH=PATH                the slosh binary (default target/release/slosh; SLOSH= skips it)
# Needs: `apt-get install openfoam` (the script itself never touches the network).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
writer="$here/openfoam_case.py"
duration="${1:-10}"
cases="${CASES:-molin peer_sway}"
dxs="${DXS:-0.02 0.01}"
max_co="${OF_MAX_CO:-0.5}"
max_dt="${OF_MAX_DT:-0.005}"

if ! [[ "$duration" =~ ^[0-9]+([.][0-9]+)?$ ]] || [ "$(awk -v d="$duration" 'BEGIN{print (d>0)}')" != 1 ]; then
    echo "usage: $0 [DURATION_S > 0]" >&2
    exit 2
fi
for exe in blockMesh interFoam multiphaseInterFoam python3; do
    if ! command -v "$exe" > /dev/null; then
        echo "bench_openfoam: '$exe' not found; install Debian's package first: apt-get install openfoam" >&2
        exit 2
    fi
done
# the Debian package finds its etc/ files through WM_PROJECT_DIR
export WM_PROJECT_DIR="${WM_PROJECT_DIR:-/usr/share/openfoam}"

if [ -n "${KEEP:-}" ]; then
    work="$KEEP"
    mkdir -p "$work"
else
    work="$(mktemp -d -t bench_openfoam.XXXXXX)"
    trap 'rm -rf "$work"' EXIT
fi

slosh_bin="${SLOSH-$here/../target/release/slosh}"
if [ -n "$slosh_bin" ] && [ ! -x "$slosh_bin" ]; then
    echo "bench_openfoam: $slosh_bin not built (cargo build --release), or set SLOSH= to skip it" >&2
    exit 2
fi

# slosh's config for a case: the case's own file, and for the Molin roll the reference's ramp of
# two periods (openfoam_case.py, `molin`); `slosh run --dx` sets dx and scales solver.dt with it
# (as `slosh bench`), so the step's mode (fixed or CFL) is the config's
slosh_config() {
    local case="$1" out="$2" yaml
    case "$case" in
        molin) yaml="$here/../config/molin_roll.yaml" ;;
        *) yaml="$here/../config/$case.yaml" ;;
    esac
    cp "$yaml" "$out"
    if [ "$case" = molin ]; then
        sed -i 's/^\(    motion:\)$/\1\n      ramp_time: 6.8667/' "$out"
        grep -q "ramp_time: 6.8667" "$out" || { echo "bench_openfoam: could not set the ramp in $out" >&2; exit 1; }
    fi
}

version="$(dpkg-query -W -f='${Version}' openfoam 2> /dev/null || echo unknown)"
rows=()
slosh_rows=()
for case in $cases; do
    for dx in $dxs; do
        dir="$work/${case}_dx${dx}"
        rm -rf "$dir"
        python3 "$writer" write --case "$case" --dx "$dx" --duration "$duration" \
            --max-co "$max_co" --max-dt "$max_dt" --out "$dir" > /dev/null
        solver="$(sed -n 's/^application *\([A-Za-z]*\);.*/\1/p' "$dir/system/controlDict")"
        (cd "$dir" && blockMesh > log.blockMesh 2>&1) || { echo "blockMesh failed in $dir" >&2; exit 1; }
        echo "bench_openfoam: $case dx $dx, $solver, $duration s ..." >&2
        status=ok
        TIMEFORMAT='%U %S %R'
        { time (cd "$dir" && "$solver" > log.solver 2>&1); } 2> "$dir/time.txt" || status=FAILED
        read -r user sys wall < "$dir/time.txt"
        cells="$(sed -n 's/.*"nx": \([0-9]*\).*/\1/p' "$dir/slosh_case.json")"
        nz="$(sed -n 's/.*"nz": \([0-9]*\).*/\1/p' "$dir/slosh_case.json")"
        steps="$(grep -c '^Time = ' "$dir/log.solver" || true)"
        last="$(grep '^Time = ' "$dir/log.solver" | tail -1 | awk '{print $3}')"
        if ! grep -q '^End' "$dir/log.solver"; then status=FAILED; fi
        rows+=("$(awk -v c="$case" -v s="$solver" -v dx="$dx" -v n="$((cells * nz))" -v d="$duration" \
            -v st="$steps" -v u="$user" -v y="$sys" -v w="$wall" -v ok="$status" -v last="${last:-0}" \
            'BEGIN{cpu=u+y; printf "| %s | %s | %s | %d | %s | %d | %.1f | %.2f | %.1f | %s |", c, s, dx, n, (ok=="ok"?d:last" (of "d")"), st, cpu, cpu/d, w, ok}')")
        if [ -n "$slosh_bin" ]; then
            echo "bench_openfoam: slosh on $case dx $dx, $duration s ..." >&2
            slosh_config "$case" "$dir/slosh.yaml"
            sstatus=ok
            { time "$slosh_bin" run "$dir/slosh.yaml" --dx "$dx" --duration "$duration" --quiet --out "$dir/slosh_out" \
                > "$dir/log.slosh" 2>&1; } 2> "$dir/time_slosh.txt" || sstatus=FAILED
            if grep -q '"diverged_at_s": *[0-9]' "$dir/slosh_out/summary.json" 2> /dev/null; then sstatus=DIVERGED; fi
            read -r suser ssys swall < "$dir/time_slosh.txt"
            slosh_rows+=("$(awk -v c="$case" -v dx="$dx" -v d="$duration" -v u="$user" -v y="$sys" \
                -v su="$suser" -v sy="$ssys" -v sw="$swall" -v ok="$sstatus" \
                'BEGIN{of=(u+y)/d; sl=(su+sy)/d; printf "| %s | %s | %.2f | %.2f | %.1f | %.2f | %s |", c, dx, sl, of, sw, sl/of, ok}')")
        fi
    done
done

echo
echo "OpenFOAM $version (Debian), serial, maxCo $max_co, maxDeltaT $max_dt s, $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| case | solver | dx (m) | cells | simulated s | steps | CPU-s | CPU-s per simulated s | wall-s | status |"
echo "|---|---|---|---|---|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
if [ ${#slosh_rows[@]} -gt 0 ]; then
    echo
    echo "slosh on the same cases, run right after each OpenFOAM run ($("$slosh_bin" --version 2> /dev/null || echo slosh), two threads; CPU-s = user + sys)"
    echo
    echo "| case | dx (m) | slosh CPU-s per simulated s | OpenFOAM CPU-s per simulated s | slosh wall-s | slosh / OpenFOAM | status |"
    echo "|---|---|---|---|---|---|---|"
    printf '%s\n' "${slosh_rows[@]}"
fi
