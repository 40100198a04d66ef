#!/usr/bin/env bash
# The real-scene benchmark, rerunnable: the five scenes of scenes/real/ (Sponza,
# Sibenik, the conference room, the dragon, the F-16), whose meshes are read from
# ../shared/meshes beside the repository (never committed; a scene whose mesh is missing is
# skipped with a message). For each scene:
#   - `penumbra compare SCENE --sampling stratified --repeat 3` (analytic against Embree
#     stratified sampling at N = 1..1024, medians of 3, all cores) into OUT/SCENE;
#   - one analytic and one sampled (N = 16, stratified) `penumbra render` under
#     `/usr/bin/time -f %M` for the peak RSS of each, the analytic render's summary giving the
#     triangle and light counts and the per-pixel counters.
# Prints the machine line, then two markdown tables (the second: the analytic phases):
#   analytic s: analytic shadow time, buffer build included; ratio: that / Embree at N = 16
#   (target <= 1.0); first N whose penumbra_max_abs <= 1/255 ("> 1024" when none), its time
#   and the analytic speedup against it (target >= 20); peak RSS analytic / sampled (target:
#   analytic <= 1.5x sampled); per pixel, summed over the lights, the entries tested /
#   passed the five formulas / events (method events; hid part of the light for the other
#   clippers), then the occlusion rays a receiver and light and the receiver-light pairs
#   that fell back to the triangle path (method events only).
# Usage: scripts/real-bench.sh [OUT_DIR] [METHOD] [SET]   (needs a release build: cargo
# build --release; default OUT_DIR out/real-bench, METHOD the analytic clipper, events by
# default: `rob` measures the buffer over triangles; SET `main`, the five scenes above, by
# default, or `placements`: the other placements of issue 18, the three scanned statues
# (statues.toml), the conference room under 24 tubes (office-24.toml) and Sponza under ten
# short tubes (sponza-10.toml), compared at N = 1..512 in one round, as their sampled
# runs at high N take minutes). Benchmarks only: no test reads these scenes.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/real-bench}
method=${2:-events}
set=${3:-main}
bin=target/release/penumbra
meshes=../shared/meshes
if [ ! -x "$bin" ]; then
  echo "real-bench: $bin not found: run cargo build --release first" >&2
  exit 2
fi
if [ ! -x /usr/bin/time ]; then
  echo "real-bench: /usr/bin/time is missing (peak RSS needs GNU time): apt-get install time" >&2
  exit 2
fi
mkdir -p "$out"

cores=$(lscpu 2>/dev/null | awk -F: '
  /^Core\(s\) per socket/ { c = $2 } /^Socket\(s\)/ { s = $2 }
  END { if (c != "" && s != "") print c * s }')
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), ${cores:-?} cores, $(nproc) threads (penumbra uses all of them)"
# scene name, then the mesh files it reads from $meshes
case "$set" in
  main)
    scenes=(
      "sponza sponza-dabrovic.obj"
      "sibenik sibenik.obj"
      "conference conference.obj"
      "dragon dragon-100k.obj"
      "f16 f-16.obj"
    )
    samples=1,2,4,8,16,32,64,128,256,512,1024
    repeat=3
    ;;
  placements)
    scenes=(
      "statues lucy-100k.obj armadillo-100k.obj stanford-bunny.obj"
      "office-24 conference.obj"
      "sponza-10 sponza-dabrovic.obj"
    )
    samples=1,2,4,8,16,32,64,128,256,512
    repeat=1
    ;;
  *)
    echo "real-bench: SET must be main or placements, not '$set'" >&2
    exit 2
    ;;
esac
max_n=${samples##*,}
echo "command: scripts/real-bench.sh $out $method $set  (compare --method $method --sampling stratified --samples $samples --repeat $repeat; render at 640x480, spp 1)"
echo
printf '| scene | triangles | lights | analytic s (build included) | Embree N=16 s | ratio | first N with penumbra_max_abs <= 1/255 | its s | speedup at equal error | peak RSS analytic / sampled MiB | per pixel entries tested / passed / %s | rays a pair | fallbacks |\n' \
  "$([ "$method" = events ] && echo events || echo hid)"
printf '|---|---|---|---|---|---|---|---|---|---|---|---|---|\n'

skipped=()
for entry in "${scenes[@]}"; do
  read -r s needed <<< "$entry"
  missing=""
  for mesh in $needed; do
    [ -f "$meshes/$mesh" ] || missing="$missing $meshes/$mesh"
  done
  if [ -n "$missing" ]; then
    skipped+=("$s:$missing missing (the meshes live in ../shared/meshes beside the repository)")
    continue
  fi
  scene=scenes/real/$s.toml
  d=$out/$s
  mkdir -p "$d"
  if ! "$bin" compare "$scene" --method "$method" --sampling stratified --samples "$samples" \
    --repeat "$repeat" --out "$d" -q > "$d/compare.log" 2>&1; then
    skipped+=("$s: penumbra compare failed, see $d/compare.log")
    continue
  fi
  for m in analytic sampled; do
    if ! /usr/bin/time -f %M -o "$d/rss-$m.txt" \
      "$bin" render "$scene" --shadows "$m" --method "$method" --samples 16 --sampling stratified \
      -o "$d/render-$m.png" -q > "$d/render-$m.log" 2>&1; then
      skipped+=("$s: penumbra render --shadows $m failed, see $d/render-$m.log")
      continue 2
    fi
  done
  # Summary lines of the analytic render: "light K: T triangles (...)" per light and
  # "per pixel: spans tested X, passed the five formulas Y, hid part of the light Z".
  tris=$(grep -m1 -oE '^ *light 1: [0-9]+ triangles' "$d/render-analytic.log" | grep -oE '[0-9]+ triangles' | cut -d' ' -f1)
  lights=$(grep -cE '^ *light [0-9]+: ' "$d/render-analytic.log" || true)
  # ("per pixel: edge entries tested X, passed the five formulas Y, crossing the light
  # plane W, events Z; occlusion rays R a receiver and light; fallbacks to the triangle
  # path F (...)" for the events method.)
  counters=$(sed -nE 's/.*per pixel: edge entries tested ([0-9.]+), passed the five formulas ([0-9.]+), crossing the light plane [0-9.]+, events ([0-9.]+); occlusion rays ([0-9.]+) a receiver and light; fallbacks to the triangle path ([0-9]+) .*/\1 \2 \3 \4 \5/p' "$d/render-analytic.log" | head -n1)
  [ -n "$counters" ] || counters="$(sed -nE 's/.*per pixel: spans tested ([0-9.]+), passed the five formulas ([0-9.]+), hid part of the light ([0-9.]+).*/\1 \2 \3 - -/p' "$d/render-analytic.log" | head -n1)"
  rss_a=$(tail -n1 "$d/rss-analytic.txt")
  rss_s=$(tail -n1 "$d/rss-sampled.txt")
  awk -F, -v scene="$s" -v tris="${tris:-?}" -v lights="${lights:-?}" -v max_n="$max_n" \
    -v counters="${counters:-? ? ? ? ?}" -v rss_a="$rss_a" -v rss_s="$rss_s" '
    NR == 1 {
      for (i = 1; i <= NF; i++) col[$i] = i
      n = split("method strategy samples shadow_s penumbra_max_abs speedup", need, " ")
      for (i = 1; i <= n; i++)
        if (!(need[i] in col)) { printf "real-bench: compare.csv has no column %s\n", need[i] > "/dev/stderr"; bad = 1; exit }
      next
    }
    $col["method"] == "analytic" { a = $col["shadow_s"]; next }
    $col["strategy"] != "stratified" { next }
    $col["samples"] == 16 { t16 = $col["shadow_s"] }
    # Rows are in increasing N; the first one under the bound is kept.
    first == "" && $col["penumbra_max_abs"] != "" && $col["penumbra_max_abs"] + 0 <= 1 / 255 {
      first = $col["samples"]; tf = $col["shadow_s"]; sp = $col["speedup"] }
    END {
      if (bad) exit 1
      split(counters, c, " ")
      ratio = (t16 > 0) ? sprintf("%.2f", a / t16) : "?"
      if (first == "") { fn = "> " max_n; fs = "-"; fsp = "-" }
      else { fn = first; fs = sprintf("%.3f", tf); fsp = sprintf("%.1fx", sp) }
      printf "| %s | %s | %s | %.3f | %.3f | %s | %s | %s | %s | %.0f / %.0f | %s / %s / %s | %s | %s |\n",
        scene, tris, lights, a, t16, ratio, fn, fs, fsp, rss_a / 1024, rss_s / 1024, c[1], c[2], c[3], c[4], c[5]
    }' "$d/compare.csv"
done

# Where the analytic time goes, scene by scene (medians of compare's rounds): the buffer
# builds (occluder gathering included), the candidate walk alone (selection-only pass),
# the clipping (visibility-only pass less the walk: for the events method its events and
# occlusion rays), the closed-form integration and the
# shading; against Embree's shadow rays at N = 16, the floor the targets compare with.
echo
printf '| scene | build s | walk s | clip s | integration and shading s | analytic s | Embree N=16 rays s |\n'
printf '|---|---|---|---|---|---|---|\n'
for entry in "${scenes[@]}"; do
  read -r s _ <<< "$entry"
  f=$out/$s/compare.csv
  [ -f "$f" ] || continue
  awk -F, -v scene="$s" '
    NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
    $col["method"] == "analytic" {
      b = $col["build_s"]; w = $col["select_s"]; c = $col["clip_s"]; sh = $col["shade_s"]; a = $col["shadow_s"] }
    $col["method"] == "sampled" && $col["strategy"] == "stratified" && $col["samples"] == 16 { r = $col["rays_s"] }
    END { printf "| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |\n", scene, b, w, c, sh, a, r }' "$f"
done
for m in "${skipped[@]}"; do
  echo "skipped $m"
done
