#!/usr/bin/env bash
# Times `splinevdb-mpi render` for 1..N ranks against one `splinevdb render` of the same view, with
# the largest rank's peak RSS (/usr/bin/time), and checks the images against the single process's.
# Writes CSV lines: ranks,wall_s,max_rank_rss_mib,sum_rss_mib,image (ranks 0 = the single process).
# On a machine with fewer cores than ranks the ranks are oversubscribed (--oversubscribe): the times
# then show the cost of the decomposition, not a speed-up.
#   tools/measure_mpi_scaling.sh IN.vdb OUT_DIR MAX_RANKS [render flags...] > scaling.csv
set -euo pipefail
in=$1; out=$2; max=$3; shift 3
build=${SPLINEVDB_BUILD_DIR:-$(dirname "$0")/../build}
mkdir -p "$out"
ext=png
for f in "$@"; do case $f in *.exr) ext=exr;; esac; done
echo "ranks,wall_s,max_rank_rss_mib,sum_rss_mib,image"
/usr/bin/time -f "%e %M" -o "$out/time_single.txt" "$build/splinevdb" render "$in" "$out/single.$ext" -q "$@"
read -r wall rss < "$out/time_single.txt"
echo "0,$wall,$(echo "scale=1; $rss/1024" | bc),$(echo "scale=1; $rss/1024" | bc),reference"
for n in $(seq 1 "$max"); do
  rm -f "$out"/rank_*.txt
  start=$(date +%s.%N)
  mpirun --oversubscribe --allow-run-as-root -np "$n" \
    sh -c '/usr/bin/time -f "%M" -o "$0/rank_$OMPI_COMM_WORLD_RANK.txt" "$@"' "$out" \
    "$build/splinevdb-mpi" render "$in" "$out/mpi$n.$ext" -q "$@"
  end=$(date +%s.%N)
  maxrss=$(cat "$out"/rank_*.txt | sort -n | tail -1)
  sumrss=$(cat "$out"/rank_*.txt | paste -sd+ | bc)
  if idiff -fail 0 -warn 0 "$out/single.$ext" "$out/mpi$n.$ext" > /dev/null 2>&1; then same=equal; else same=differs; fi
  echo "$n,$(echo "$end - $start" | bc),$(echo "scale=1; $maxrss/1024" | bc),$(echo "scale=1; $sumrss/1024" | bc),$same"
done
