#!/usr/bin/env bash
# Formats the C++ sources (.cpp and .h under src/, include/, tools/, tests/ and python/, the data
# folders left out) with clang-format and the repository's .clang-format (100 columns).
# Usage: tools/format.sh [--check] [FILE...]
#   FILE...  only these files (default: every source)
#   --check  changes nothing: lists the files clang-format would change (clang-format
#            --dry-run -Werror) and exits 1 when there is one
# The sources are formatted with Debian 12's clang-format 14; other versions may lay some
# constructs out differently, so the script warns when it runs another.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
check=0
files=()
for arg in "$@"; do
  case "$arg" in
    --check) check=1 ;;
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "format.sh: unknown option $arg: expected --check or file names" >&2; exit 2 ;;
    *) files+=("$arg") ;;
  esac
done
bash "$root/tools/install-deps.sh" >/dev/null
version=$(clang-format --version | sed -n 's/.*version \([0-9][0-9]*\)\..*/\1/p')
[ "$version" = 14 ] || echo "format.sh: warning: clang-format ${version:-(unknown)} is not 14, the version the sources are formatted with" >&2
if [ ${#files[@]} -eq 0 ]; then
  cd "$root"
  while IFS= read -r -d '' f; do files+=("$f"); done < <(
    find src include tools tests python -name data -prune -o -name __pycache__ -prune \
         -o -type f \( -name '*.cpp' -o -name '*.h' \) -print0 | sort -z)
fi
for f in "${files[@]}"; do
  [ -f "$f" ] || { echo "format.sh: $f: no such file: expected a source file" >&2; exit 2; }
done
if [ "$check" -eq 0 ]; then
  clang-format -i --style=file "${files[@]}"
  exit 0
fi
unformatted=()
for f in "${files[@]}"; do
  clang-format --dry-run -Werror --style=file "$f" >/dev/null 2>&1 || unformatted+=("$f")
done
if [ ${#unformatted[@]} -gt 0 ]; then
  printf '%s\n' "${unformatted[@]}"
  echo "format.sh: ${#unformatted[@]} of ${#files[@]} files are not formatted: run tools/format.sh" >&2
  exit 1
fi
echo "format.sh: all ${#files[@]} files are formatted"
