#!/usr/bin/env python3
"""Checks the size rules of CONTRIBUTING.md: no source file over MAX_FILE lines and no function
over MAX_FUNCTION lines in src/, include/, tools/ and python/, except the ones listed in
tools/size_exceptions.txt with the reason they stay long.

A function is found as the code is formatted here: a definition's opening brace alone on a line
at column 0, its closing brace at column 0 (class and namespace bodies are skipped: their line
before the brace starts with class, struct, union, enum or namespace). Functions defined inside a
class body are not measured. Prints every file and function over its limit as FILE:LINE: and
exits 1 when one is not listed, or when a listed one is within the limits (a stale entry).

Usage: check_sizes.py [REPO_ROOT] [--report]   (--report lists the longest ones and exits 0)
"""
import os
import re
import sys

MAX_FILE = 600
MAX_FUNCTION = 80
ROOTS = ("src", "include", "tools", "python")
SKIP_DIRS = {"data", "__pycache__"}
BODY = re.compile(r"^\s*(template\s*<.*>\s*)?(class|struct|union|enum|namespace)\b")


def sources(root):
    for top in ROOTS:
        for dirpath, dirs, files in os.walk(os.path.join(root, top)):
            dirs[:] = [d for d in dirs if d not in SKIP_DIRS]
            for f in sorted(files):
                if f.endswith((".cpp", ".h")):
                    yield os.path.join(dirpath, f)


def functions(lines):
    """(first line, length, name) of each function defined with a brace at column 0."""
    i = 0
    while i < len(lines):
        if lines[i] == "{" and i > 0:
            k = i - 1
            while k > 0 and lines[k].strip() == "":
                k -= 1
            head = k
            while head > 0 and "(" not in lines[head] and not BODY.match(lines[head]):
                head -= 1
            end = i + 1
            while end < len(lines) and not lines[end].startswith("}"):
                end += 1
            if not BODY.match(lines[head]) and not BODY.match(lines[k]):
                m = re.search(r"([A-Za-z_~][\w:~<>]*)\s*\(", lines[head])
                yield head + 1, end - head + 1, m.group(1) if m else lines[head].strip()[:40]
            i = end
        i += 1


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    report = "--report" in sys.argv
    root = os.path.abspath(args[0] if args else os.path.join(os.path.dirname(__file__), ".."))
    allowed = set()
    exceptions = os.path.join(root, "tools", "size_exceptions.txt")
    if os.path.exists(exceptions):
        for line in open(exceptions):
            line = line.split("#", 1)[0].strip()
            if line:
                allowed.add(line.split()[0])
    bad, rows, over = [], [], set()
    for path in sources(root):
        rel = os.path.relpath(path, root)
        lines = open(path, encoding="utf-8", errors="replace").read().split("\n")
        if len(lines) > MAX_FILE:
            rows.append((len(lines), rel, 1, "(file)"))
            over.add(rel)
            if rel not in allowed:
                bad.append(f"{rel}:1: {len(lines)} lines: expected at most {MAX_FILE}")
        for first, length, name in functions(lines):
            rows.append((length, rel, first, name))
            if length > MAX_FUNCTION:
                over.add(f"{rel}:{name}")
            if length > MAX_FUNCTION and f"{rel}:{name}" not in allowed:
                bad.append(f"{rel}:{first}: {name} is {length} lines: expected at most {MAX_FUNCTION}")
    if report:
        for length, rel, first, name in sorted(rows, reverse=True)[:40]:
            print(f"{length:5d}  {rel}:{first}  {name}")
        return 0
    for entry in sorted(allowed - over):
        bad.append(f"tools/size_exceptions.txt: {entry} is within the limits now: remove its entry")
    for b in bad:
        print(b)
    if bad:
        print(f"{len(bad)} over the limits: shorten them, or list them in tools/size_exceptions.txt with the reason")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
