# Sourced by the tools/compare_*.sh scripts: wall-clock helpers for alternated whole-process runs.
# secs CMD...: runs CMD (output discarded) and prints its wall time in seconds.
secs() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>&1; t1=$(date +%s.%N); echo "$t1 - $t0" | bc -l; }
# median X...: the median of the numbers (the upper one of an even count's middle pair).
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
# setup_bench "$@": sets root, bin (arg 1), work (arg 2, else a temporary directory) and runs (arg 3, else $1 of the caller's default).
setup_bench() {
  root=$(cd "$(dirname "${BASH_SOURCE[1]}")/.." && pwd)
  bin=${1:-${SPLINEVDB_BUILD_DIR:-$root/build}/splinevdb}
  work=${2:-$(mktemp -d)}
  runs=${3:-$default_runs}
  py=/usr/bin/python3
  mkdir -p "$work"
}
