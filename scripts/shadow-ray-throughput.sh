#!/usr/bin/env bash
# Shadow-ray throughput of two penumbra binaries, alternated in one run (the cost
# of the receiver-exclusion filter and of ending rays short of the light), on the teapot grid
# with sampled shadows, N = 16, all cores. Prints each run's M rays/s (wall) and the ratio
# of the medians, second binary over first.
# Usage: scripts/shadow-ray-throughput.sh OLD_BINARY [NEW_BINARY] [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1
new=${2:-target/release/penumbra}
runs=${3:-5}
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
rate() {
  "$1" render scenes/teapot-grid.toml --shadows sampled --samples 16 -q -o /tmp/penumbra-throughput.png 2>&1 |
    sed -n 's/.*shadow rays [0-9]* (\([0-9.]*\) M\/s wall).*/\1/p'
}
a=(); b=()
for _ in $(seq "$runs"); do
  a+=("$(rate "$old")"); b+=("$(rate "$new")")
  echo "old ${a[-1]}  new ${b[-1]}"
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}'; }
ma=$(median "${a[@]}"); mb=$(median "${b[@]}")
echo "median old $ma, new $mb M rays/s; new / old = $(awk -v a="$ma" -v b="$mb" 'BEGIN {printf "%.2f", b / a}')"
