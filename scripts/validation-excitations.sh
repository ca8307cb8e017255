#!/usr/bin/env bash
# The README's validation against the measured TSG18F line (Hu et al. 2025, 120 km/h, 110 N):
# the steady-running model with one excitation the bare model lacks, at a few sizes, over seeds
# 1-5: the mean over the seeds of the 20 Hz mean, sigma, max and min, and sigma's range. An
# inverse estimate reads off the size whose mean sigma is the measured 12.85 N.
# Usage: scripts/validation-excitations.sh [path/to/pcsim]   (default target/release/pcsim)
set -euo pipefail
pcsim="${1:-target/release/pcsim}"
base=(--set pantograph.preset=tsg18f --set train.speed_kmh=120 --set pantograph.uplift_n=110)
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
one() {
    # prints: mean sigma max min verdict
    rm -rf "$out/run"
    "$pcsim" run "${base[@]}" "$@" --trace none --out "$out/run" >/dev/null 2>&1 || true
    python3 - "$out/run/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(s["mean_n"], s["std_n"], s["max_n"], s["min_n"], s["verdict"])
PY
}
row() {
    local label="$1" key="$2" value="$3" seedkey="$4"
    local all=""
    for seed in 1 2 3 4 5; do
        all+="$(one --set "$key=$value" --set "$seedkey=$seed")"$'\n'
    done
    python3 - "$label" "$value" <<PY
import sys
rows = [l.split() for l in """$all""".strip().splitlines()]
v = [[float(x) for x in r[:4]] for r in rows]
n = len(v)
m = [sum(r[i] for r in v) / n for i in range(4)]
sig = [r[1] for r in v]
verdicts = sorted(set(r[4] for r in rows))
print(f"| {sys.argv[1]} {sys.argv[2]} | {m[0]:.2f} | {m[1]:.2f} ({min(sig):.2f}–{max(sig):.2f}) | {m[2]:.2f} | {m[3]:.2f} | {', '.join(verdicts)} |")
PY
}
echo "| excitation, size | mean (N) | σ (N), mean (range) over seeds 1–5 | max (N) | min (N) | verdicts |"
echo "|---|---|---|---|---|---|"
for v in 0.4 0.5 0.6; do
    row "joint steps σ_d (mm)" catenary.irregularity.joint_step_sigma_mm "$v" catenary.irregularity.seed
done
for v in 0.5 0.6 0.7; do
    row "joint kinks σ_κ (mrad)" catenary.irregularity.joint_kink_sigma_mrad "$v" catenary.irregularity.seed
done
for v in 0.08 0.1 0.12; do
    row "roof motion RMS, 0.5–10 Hz (mm)" train.roof.rms_mm "$v" train.roof.seed
done
