#!/usr/bin/env bash
# Two (or more) builds of penumbra against each other on one scene, in alternated rounds so
# that the load of a shared machine falls on all of them alike: each round renders the
# scene once with each binary (analytic shadows, the scene's own settings), and the
# medians of the summary's "shadow build" and "shadows" phases (wall) and of the process's
# user CPU time are printed per binary. How the levers of docs/results.md ("Measured and
# dropped") were compared: copy each build's target/release/penumbra aside, then
#   scripts/ab-render.sh scenes/real/dragon.toml 5 /tmp/before /tmp/after
# Needs GNU time (/usr/bin/time). Benchmarks only: no test runs it.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: scripts/ab-render.sh SCENE ROUNDS BINARY..." >&2
  exit 2
fi
scene=$1 rounds=$2
shift 2
log=$(mktemp)
trap 'rm -f "$log"' EXIT
for _ in $(seq "$rounds"); do
  for bin in "$@"; do
    /usr/bin/time -f "cpu %U" "$bin" render "$scene" --shadows analytic -o "$log.png" 2>&1 \
      | sed -nE 's/.*shadow build ([0-9.]+) s \| shadows ([0-9.]+) s.*/\1 \2/p; s/^cpu ([0-9.]+)$/\1/p' \
      | paste -sd' ' | sed "s#^#$bin #" >> "$log"
  done
done
rm -f "$log.png"
median() { sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
for bin in "$@"; do
  b=$(awk -v b="$bin" '$1 == b { print $2 }' "$log" | median)
  s=$(awk -v b="$bin" '$1 == b { print $3 }' "$log" | median)
  c=$(awk -v b="$bin" '$1 == b { print $4 }' "$log" | median)
  echo "$bin: shadow build $b s, shadows $s s, user CPU $c s (medians of $rounds)"
done
