#!/usr/bin/env bash
# Whole-process wall time of `pcsim run` on the peer's case, side by side with a peer simulator.
#
#   scripts/peer-compare.sh [--runs N] [--peer 'COMMAND']
#
# The case: a 30-span line, 200 catenary modes, dt = 5e-5 s (every other key at pcsim's
# default: hu2025-case2 line, dsa250 pantograph, 200 km/h), the pantograph starting at the first
# support and the statistics over spans 8 to 22. pcsim runs it with `--trace none` (summary.json
# only) and with the default `--trace csv`, each run a fresh process, the commands interleaved
# run by run so that a change in the machine's load hits all of them alike.
#
# The peer is optional: give the shell command that runs it on the same case with --peer (or in
# PEER_CMD); it runs in a scratch directory. Without it the script says so and times pcsim alone.
# With it, the script prints the ratio peer / pcsim (median over the runs, and its range: the
# fastest peer run over the slowest pcsim run up to the slowest peer run over the fastest pcsim
# run) and whether `pcsim run --trace none` meets the goal of 300 times the peer's speed.
#
# PCSIM is the binary (default target/release/pcsim, built with `cargo build --release` when
# absent). Times are wall-clock from a monotonic clock, in seconds, min / median / max.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=9
peer="${PEER_CMD:-}"
while [ $# -gt 0 ]; do
    case "$1" in
        --runs) runs="$2"; shift 2 ;;
        --peer) peer="$2"; shift 2 ;;
        -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "peer-compare: unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
done
case "$runs" in ''|*[!0-9]*|0) echo "peer-compare: --runs must be a positive integer" >&2; exit 2 ;; esac
pcsim="${PCSIM:-target/release/pcsim}"
if [ ! -x "$pcsim" ]; then
    echo "peer-compare: building $pcsim" >&2
    cargo build --release -q
fi
pcsim="$(cd "$(dirname "$pcsim")" && pwd)/$(basename "$pcsim")"
case_args=(--set catenary.spans=30 --set solver.modes=200 --set solver.dt_s=5e-5
           --set train.start_m=0 --set stats.skip_start_spans=8 --set stats.skip_end_spans=8)
scratch="$(mktemp -d "${TMPDIR:-/tmp}/pcsim-peer-XXXXXX")"
trap 'rm -rf "$scratch"' EXIT

now() { date +%s%N; }
# Runs "$@" once and prints its wall time in seconds; a failing command stops the script.
timed() {
    local t0 t1
    t0=$(now)
    if ! "$@" >"$scratch/last.out" 2>&1; then
        echo "peer-compare: '$*' failed:" >&2
        tail -5 "$scratch/last.out" >&2
        exit 1
    fi
    t1=$(now)
    awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f\n", (b - a) / 1e9 }'
}

names=(none csv)
[ -n "$peer" ] && names+=(peer)
for n in "${names[@]}"; do : >"$scratch/$n.times"; done
# One untimed run of each first (page cache, the peer's imports).
"$pcsim" run "${case_args[@]}" --trace none --out "$scratch/warm" >/dev/null 2>&1
if [ -n "$peer" ]; then (cd "$scratch" && bash -c "$peer") >/dev/null 2>&1 || true; fi
for ((i = 1; i <= runs; i++)); do
    timed "$pcsim" run "${case_args[@]}" --trace none --out "$scratch/none" >>"$scratch/none.times"
    timed "$pcsim" run "${case_args[@]}" --out "$scratch/csv" >>"$scratch/csv.times"
    if [ -n "$peer" ]; then
        (cd "$scratch" && timed bash -c "$peer") >>"$scratch/peer.times"
    fi
done

# min median max of a file of numbers
stats() { sort -g "$1" | awk '{ v[NR] = $1 } END { printf "%.4f %.4f %.4f\n", v[1], (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2), v[NR] }'; }
echo "pcsim: $("$pcsim" --version); the case: ${case_args[*]}"
"$pcsim" run "${case_args[@]}" --trace none --out "$scratch/show" | sed -n '2,3p'
printf '%-34s %9s %9s %9s   (%d runs, s)\n' "whole-process wall" min median max "$runs"
read -r n0 n1 n2 <<<"$(stats "$scratch/none.times")"
read -r c0 c1 c2 <<<"$(stats "$scratch/csv.times")"
printf '%-34s %9s %9s %9s\n' "pcsim run --trace none" "$n0" "$n1" "$n2"
printf '%-34s %9s %9s %9s\n' "pcsim run (trace.csv)" "$c0" "$c1" "$c2"
if [ -z "$peer" ]; then
    echo "peer: not given (--peer 'COMMAND' or PEER_CMD); timed pcsim only"
    exit 0
fi
read -r p0 p1 p2 <<<"$(stats "$scratch/peer.times")"
printf '%-34s %9s %9s %9s\n' "peer: $peer" "$p0" "$p1" "$p2"
awk -v p0="$p0" -v p1="$p1" -v p2="$p2" -v n0="$n0" -v n1="$n1" -v n2="$n2" \
    -v c0="$c0" -v c1="$c1" -v c2="$c2" 'BEGIN {
    printf "peer / pcsim --trace none: %.3g (range %.3g to %.3g); goal 300: %s\n",
        p1 / n1, p0 / n2, p2 / n0, (p1 / n1 >= 300 ? "met" : "not met")
    printf "peer / pcsim with trace.csv: %.3g (range %.3g to %.3g)\n", p1 / c1, p0 / c2, p2 / c0
}'
