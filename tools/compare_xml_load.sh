#!/usr/bin/env bash
# The process start-up cost of the XML libraries a .vti reader could link: dlopen(RTLD_NOW) of
# expat (what splinevdb links), libxml2 and VTK's vtkIOXML (python3-vtk9's libvtk9.1, if installed),
# in fresh processes, median of 11; prints milliseconds, the shared libraries loaded, and the ratio to expat.
# Usage: tools/compare_xml_load.sh
set -euo pipefail
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/load.c" <<'C'
#include <dlfcn.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
int main(int argc, char** argv)
{
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    void* h = dlopen(argv[1], RTLD_NOW | RTLD_GLOBAL);
    clock_gettime(CLOCK_MONOTONIC, &b);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    FILE* m = fopen("/proc/self/maps", "r");
    char line[4096], seen[512][256];
    int n = 0;
    while (fgets(line, sizeof line, m)) {
        char* p = strchr(line, '/');
        if (!p || !strstr(p, ".so")) continue;
        int dup = 0;
        for (int k = 0; k < n; ++k) dup |= strncmp(seen[k], p, 255) == 0;
        if (!dup && n < 512) strncpy(seen[n++], p, 255);
    }
    printf("%.3f %d\n", (b.tv_sec - a.tv_sec) * 1e3 + (b.tv_nsec - a.tv_nsec) / 1e6, n);
    return 0;
}
C
# libm and libstdc++ loaded up front, as in a C++ program (VTK's kissfft needs libm's IFUNCs first).
cc -O2 "$tmp/load.c" -o "$tmp/load" -ldl -Wl,--no-as-needed -lm -lstdc++
base=$("$tmp/load" libc.so.6 | cut -d' ' -f2)
median() { for r in $(seq 11); do "$tmp/load" "$1"; done | sort -n | sed -n 6p; }
ref=
for lib in libexpat.so.1 libxml2.so.2 libvtkIOXML-9.1.so.1; do
  if ! "$tmp/load" "$lib" >/dev/null 2>&1; then echo "$lib: not installed"; continue; fi
  read -r ms libs <<<"$(median "$lib")"
  [ -n "$ref" ] || ref=$ms
  printf '%-24s %8.2f ms  %3d shared libraries more  %7.1fx expat\n' "$lib" "$ms" $((libs - base)) \
    "$(echo "$ms / $ref" | bc -l)"
done
