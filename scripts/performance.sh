#!/usr/bin/env bash
# The "Performance" measurements of docs/results.md, rerunnable: for each scene, one
# `penumbra compare` run (analytic against Embree stratified sampling at N = 1..1024, medians
# of 3, all cores), then `penumbra scaling`. Prints, per scene:
#   target 1: analytic shadow time / Embree shadow time at N = 16 (<= 1 is met);
#   target 2: the first N whose maximum penumbra error is <= 1/255 and the analytic
#             speedup against it (>= 20 is met);
#   target 3: buffer build / analytic shadow time (<= 20% is met);
# and the scaling table (target 3's slope, target 4's bytes per entry and peak RSS).
# Usage: scripts/performance.sh [OUT_DIR]   (needs a release build: cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/performance}
bin=target/release/penumbra
mkdir -p "$out"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
printf '| scene | analytic s | N=16 s | target 1 ratio | first N with max penumbra error <= 1/255 | its s | target 2 speedup | build share |\n'
printf '|---|---|---|---|---|---|---|---|\n'
for s in teapot-grid airplane-blocks sample-a sample-b; do
  "$bin" compare "scenes/$s.toml" --sampling stratified --repeat 5 --out "$out/$s" -q > "$out/$s.log" 2>&1
  awk -F, -v scene="$s" '
    NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    $col["method"] == "analytic" { a = $col["shadow_s"]; b = $col["build_s"]; next }
    $col["samples"] == 16 { t16 = $col["shadow_s"] }
    first == "" && $col["penumbra_max_abs"] != "" && $col["penumbra_max_abs"] <= 1 / 255 {
      first = $col["samples"]; tf = $col["shadow_s"]; sp = $col["speedup"] }
    END {
      if (first == "") { printf "| %s | %.3f | %.3f | %.2f | > 1024 | - | - | %.0f%% |\n", scene, a, t16, a / t16, 100 * b / a; exit }
      printf "| %s | %.3f | %.3f | %.2f | %s | %.3f | %.1f | %.0f%% |\n", scene, a, t16, a / t16, first, tf, sp, 100 * b / a
    }' "$out/$s/compare.csv"
done
"$bin" scaling
