#!/usr/bin/env python3
"""Checks that the #include lines of include/ and src/ follow the stage order.

A file belongs to the stage of the folder it sits in (include/splinevdb/STAGE/... or
src/STAGE/...). It may include headers of its own stage and of the stages listed before it in
STAGES; util/ may be included from anywhere. Includes of system and third-party headers
(<openvdb/...>, <vector>) and of splinevdb/Version.h are not stages and are not checked.
Prints every include that runs against the order as FILE:LINE: and exits 1 if there is one.

Usage: check_stage_order.py [REPO_ROOT]
"""
import os
import re
import sys

# Lowest first. The data flows read -> grid -> coeff -> sample -> march -> shade -> write; the
# includes follow it with two exceptions, where a stage uses a type or a call of the stage after
# it: the readers fill grid/DenseVolume.h (the dense array the grid stage converts), so grid sits
# beneath read; the marcher calls the shading (Blinn-Phong, transfer functions), so shade sits
# beneath march.
STAGES = [
    "plugin",    # dlopen of the image/DICOM plugins and the image plugin's table (src only)
    "io",        # .vdb reading after a structure check, initialize()
    "grid",      # DenseVolume and its transform; DenseVolume -> FloatGrid
    "read",      # dense inputs into a DenseVolume
    "coeff",     # B-spline coefficients, dense and sparse
    "sample",    # kernels, filters, the Sampler
    "shade",     # Blinn-Phong, transfer functions
    "march",     # camera, ray marcher, render, its framebuffer
    "distrib",   # bricks, halos and the compositing maths of sort-last distributed rendering (no MPI)
    "write",     # atomic .vdb and image writers
    "probe",     # point sampling of a .vdb (the CLI's `sample`), its results written atomically
    "pipeline",  # convert and info: the stages in order
    "bench",     # the benchmark harness (splinevdb_bench, not installed)
]
ANYWHERE = {"util"}
RANK = {s: i for i, s in enumerate(STAGES)}

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def stage_of_path(rel):
    """Stage of a file given relative to the repository root, or None."""
    parts = rel.split("/")
    if len(parts) >= 4 and parts[0] == "include" and parts[1] == "splinevdb":
        return parts[2]
    if len(parts) >= 3 and parts[0] == "src":
        return parts[1]
    return None


def included_stage(rel, kind, target):
    """Stage of the header an #include names, or None for headers outside the stages."""
    if kind == "<":
        m = re.match(r"splinevdb/([^/]+)/", target)
        return m.group(1) if m else None
    # a quoted include is relative to the including file
    path = os.path.normpath(os.path.join(os.path.dirname(rel), target))
    return stage_of_path(path.replace(os.sep, "/"))


def main():
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), ".."))
    errors = []
    files = 0
    for top in ("include", "src"):
        for dirpath, _, names in os.walk(os.path.join(root, top)):
            for name in sorted(names):
                if not name.endswith((".h", ".hpp", ".cpp", ".cc")):
                    continue
                rel = os.path.relpath(os.path.join(dirpath, name), root).replace(os.sep, "/")
                own = stage_of_path(rel)
                if own is None:
                    continue
                if own not in RANK and own not in ANYWHERE:
                    errors.append(f"{rel}: folder '{own}' is not a stage: expected one of "
                                  f"{', '.join(['util'] + STAGES)} (add it to STAGES in {os.path.basename(__file__)})")
                    continue
                files += 1
                with open(os.path.join(root, rel), encoding="utf-8") as f:
                    for n, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if not m:
                            continue
                        dep = included_stage(rel, m.group(1), m.group(2))
                        if dep is None or dep == own or dep in ANYWHERE:
                            continue
                        if dep not in RANK:
                            errors.append(f"{rel}:{n}: includes {m.group(2)} of folder '{dep}', which is not a stage")
                        elif own in ANYWHERE:
                            errors.append(f"{rel}:{n}: util/ includes {m.group(2)} of stage '{dep}': "
                                          "expected util/ to include only util/")
                        elif RANK[dep] > RANK[own]:
                            errors.append(f"{rel}:{n}: stage '{own}' includes {m.group(2)} of stage '{dep}', "
                                          f"which comes after it: expected only stages up to '{own}' "
                                          f"({' < '.join(STAGES)}; util anywhere)")
    for e in errors:
        print(e)
    if errors:
        print(f"{len(errors)} include(s) against the stage order")
        return 1
    print(f"stage order kept by the includes of {files} files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
