#!/usr/bin/python3
"""Checks talus's module layering: a module includes only itself and the modules before it.

The module order (lowest first) and the modules allowed to call MPI directly are written in
ONE place, the top-level CMakeLists.txt (`set(TALUS_MODULES ...)` and
`set(TALUS_MPI_MODULES ...)`); CMake passes them here with --order and --mpi, and without
those options the two lists are read from ROOT/CMakeLists.txt.

Scanned: every file under ROOT/include/talus/<module>/ and ROOT/src/<module>/ (C++ sources
and headers), plus any FILE given on the command line (its module is taken from the
include/talus/<module>/ or src/<module>/ part of its path). Failures, one line each, as
FILE:LINE: ...:
  - `#include "talus/<m>/..."` of a module m after the file's own module (wrong way), or of a
    module that is not in the order;
  - a folder of include/talus/ or src/ that is not a module of the order;
  - raw MPI (an `MPI_...` identifier or `#include <mpi.h>`, comments and strings not
    counted) in a module that is not in the MPI list.
  - with --lib MODULE=PATH (static libraries of the modules, for the build's test): a symbol
    that MODULE's library needs and that only a module outside its links defines (a call the
    wrong way, which a static link may let through when the other library comes later);
  - with ROOT/CMakeLists.txt's talus_module(NAME USES ...) targets: a module whose USES
    (its target's links) is not exactly the set of modules it includes directly.
Exit status 0 when there is none, 1 otherwise (2: bad usage). --report also prints, per
module, its direct includes of other modules and its count of raw MPI uses (MPI_ names and
#include <mpi.h> lines) and, among them, of MPI calls (an MPI_ name followed by "(").

Usage: check_layers.py [--root ROOT] [--order a,b,...] [--mpi a,b,...] [--report]
                       [--lib MODULE=PATH ...] [FILE...]
"""

import argparse
import os
import re
import subprocess
import sys

SUFFIXES = (".hpp", ".h", ".cpp", ".cc", ".ipp", ".inl")
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*"talus/([^/"]+)/[^"]*"')
MPI_HEADER_RE = re.compile(r"^\s*#\s*include\s*<mpi\.h>")
MPI_NAME_RE = re.compile(r"\bMPI_[A-Za-z0-9_]*")
MPI_CALL_RE = re.compile(r"\bMPI_[A-Za-z0-9_]*\s*\(")


def cmake_list(cmake_text, name):
    """The items of `set(NAME a b c)` in a CMake file (comments dropped), or None."""
    m = re.search(r"set\(\s*" + re.escape(name) + r"\b([^)]*)\)", cmake_text)
    if not m:
        return None
    body = "\n".join(line.split("#", 1)[0] for line in m.group(1).splitlines())
    return body.split()


def cmake_module_uses(cmake_text):
    """{module: [USES...]} of the `talus_module(NAME ... USES a b ...)` calls of a CMake file."""
    uses = {}
    for m in re.finditer(r"^\s*talus_module\(\s*([A-Za-z0-9_]+)([^)]*)\)", cmake_text, re.M):
        words = m.group(2).split()
        listed, on = [], False
        for w in words:
            if w in ("USES", "SOURCES", "EXECUTABLE"):
                on = w == "USES"
            elif on:
                listed.append(w)
        uses[m.group(1)] = listed
    return uses


def archive_symbols(path):
    """(defined, undefined) external symbol names of a static library, by nm."""
    out = subprocess.run(["nm", "-g", "-P", path], capture_output=True, text=True, check=True)
    defined, undefined = set(), set()
    for line in out.stdout.splitlines():
        f = line.split()
        if len(f) < 2 or f[0].endswith(":"):
            continue  # "lib.a[obj.o]:" member headers
        (undefined if f[1] in ("U", "w", "v") else defined).add(f[0])
    return defined, undefined


def demangle(name):
    try:
        out = subprocess.run(["c++filt", name], capture_output=True, text=True, check=True)
        return out.stdout.strip() or name
    except (OSError, subprocess.CalledProcessError):
        return name


def link_errors(libs, targets, rank):
    """Calls from a module library into a module that is not among its (transitive) links."""
    closure = {}

    def below(m):
        if m not in closure:
            closure[m] = set()
            for d in targets.get(m, []):
                closure[m] |= {d} | below(d)
        return closure[m]

    syms = {m: archive_symbols(p) for m, p in libs.items()}
    errors = []
    for m in sorted(libs, key=rank.get):
        reach = {m} | below(m)
        have = set().union(*(syms[d][0] for d in reach if d in syms))
        for name in sorted(syms[m][1] - have):
            owners = sorted((d for d in syms if d not in reach and name in syms[d][0]), key=rank.get)
            if owners:
                errors.append(f"{libs[m]}: {m} calls {demangle(name)}, defined in "
                              f"{', '.join(owners)}, which talus_{m} does not link")
    return errors


def strip_comments_and_strings(text):
    """Text with comments and string/char literals blanked, newlines kept (lines unchanged)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def module_of(path, root):
    """(module, None) for a path under include/talus/<m>/ or src/<m>/, else (None, reason)."""
    rel = os.path.relpath(os.path.abspath(path), os.path.abspath(root))
    parts = rel.replace(os.sep, "/").split("/")
    if len(parts) >= 4 and parts[0] == "include" and parts[1] == "talus":
        return parts[2], None
    if len(parts) >= 3 and parts[0] == "src":
        return parts[1], None
    for k in range(len(parts) - 2):  # a fake tree's path, e.g. /tmp/x/src/io/a.cpp
        if parts[k] == "include" and parts[k + 1] == "talus" and k + 3 < len(parts):
            return parts[k + 2], None
        if parts[k] == "src" and k + 2 < len(parts):
            return parts[k + 1], None
    return None, "not under include/talus/<module>/ or src/<module>/"


def tree_files(root):
    files = []
    for top in (os.path.join(root, "include", "talus"), os.path.join(root, "src")):
        if not os.path.isdir(top):
            continue
        for dirpath, dirnames, filenames in os.walk(top):
            dirnames.sort()
            for f in sorted(filenames):
                if f.endswith(SUFFIXES):
                    files.append(os.path.join(dirpath, f))
    return files


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", default=os.path.join(os.path.dirname(__file__), ".."))
    ap.add_argument("--order", help="modules, lowest first, comma-separated")
    ap.add_argument("--mpi", help="modules allowed to call MPI, comma-separated")
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--lib", action="append", default=[], metavar="MODULE=PATH",
                    help="a module's static library: also check that its undefined symbols "
                         "are not defined only by modules it does not link (by nm)")
    ap.add_argument("files", nargs="*", help="extra files to check")
    args = ap.parse_args(argv)
    root = os.path.normpath(args.root)

    cmake_text = None
    order = args.order.split(",") if args.order else None
    mpi = args.mpi.split(",") if args.mpi is not None else None
    try:
        with open(os.path.join(root, "CMakeLists.txt"), encoding="utf-8") as f:
            cmake_text = f.read()
    except OSError as e:
        if order is None or mpi is None:
            print(f"check_layers: {e}", file=sys.stderr)
            return 2
    if order is None or mpi is None:
        order = order or cmake_list(cmake_text, "TALUS_MODULES")
        mpi = mpi if mpi is not None else cmake_list(cmake_text, "TALUS_MPI_MODULES")
    if not order or mpi is None:
        print("check_layers: no module order (TALUS_MODULES) or MPI list (TALUS_MPI_MODULES)",
              file=sys.stderr)
        return 2
    mpi = [m for m in mpi if m]
    rank = {m: i for i, m in enumerate(order)}
    for m in mpi:
        if m not in rank:
            print(f"check_layers: MPI module '{m}' is not in the order", file=sys.stderr)
            return 2

    errors = []
    uses = {m: set() for m in order}
    mpi_count = {m: 0 for m in order}
    mpi_calls = {m: 0 for m in order}
    for top in ("include/talus", "src"):
        d = os.path.join(root, top)
        if os.path.isdir(d):
            for name in sorted(os.listdir(d)):
                if os.path.isdir(os.path.join(d, name)) and name not in rank:
                    errors.append(f"{os.path.join(top, name)}/: folder '{name}' is not a module "
                                  f"of the order ({', '.join(order)})")

    files = tree_files(root) + list(args.files)
    for path in files:
        shown = os.path.relpath(path, root) if not os.path.isabs(path) or \
            os.path.abspath(path).startswith(os.path.abspath(root) + os.sep) else path
        module, why = module_of(path, root)
        if module is None:
            errors.append(f"{shown}: {why}")
            continue
        if module not in rank:
            continue  # reported once for its folder (or below, for an extra file)
        try:
            with open(path, encoding="utf-8", errors="replace") as f:
                text = f.read()
        except OSError as e:
            errors.append(f"{shown}: {e}")
            continue
        code = strip_comments_and_strings(text).split("\n")
        for lineno, line in enumerate(text.split("\n"), start=1):
            m = INCLUDE_RE.match(line)
            if m:
                target = m.group(1)
                if target not in rank:
                    errors.append(f"{shown}:{lineno}: {module} includes '{target}', which is not "
                                  f"a module of the order")
                elif rank[target] > rank[module]:
                    errors.append(f"{shown}:{lineno}: wrong-way include: {module} -> {target} "
                                  f"({target} comes after {module})")
                elif target != module:
                    uses[module].add(target)
            stripped = code[lineno - 1] if lineno - 1 < len(code) else ""
            names = MPI_NAME_RE.findall(stripped)
            header = MPI_HEADER_RE.match(line) is not None
            mpi_calls[module] += len(MPI_CALL_RE.findall(stripped))
            if names or header:
                mpi_count[module] += len(names) + (1 if header else 0)
                if module not in mpi:
                    what = "#include <mpi.h>" if header else ", ".join(sorted(set(names)))
                    errors.append(f"{shown}:{lineno}: raw MPI in {module} ({what}); only "
                                  f"{', '.join(mpi)} may call MPI")
    for path in args.files:
        module, _ = module_of(path, root)
        if module is not None and module not in rank:
            errors.append(f"{path}: module '{module}' is not in the order")

    # The targets' links (talus_module(NAME USES ...) in CMakeLists.txt) must be the modules
    # each one includes directly: no missing link, none to spare.
    targets = cmake_module_uses(cmake_text) if cmake_text else {}
    for m in order if targets else []:
        if m not in targets:
            errors.append(f"CMakeLists.txt: module '{m}' has no talus_module({m} ...) target")
            continue
        listed = set(targets[m])
        for d in sorted(uses[m] - listed, key=rank.get):
            errors.append(f"CMakeLists.txt: talus_module({m}) does not list {d} in USES, but "
                          f"{m} includes talus/{d}/")
        for d in sorted(listed - uses[m], key=lambda x: rank.get(x, -1)):
            errors.append(f"CMakeLists.txt: talus_module({m}) lists {d} in USES, but {m} "
                          f"includes nothing of {d}")

    libs = dict(x.split("=", 1) for x in args.lib)
    if libs:
        bad = [m for m in libs if m not in rank]
        if bad:
            print(f"check_layers: --lib of unknown module(s) {', '.join(bad)}", file=sys.stderr)
            return 2
        errors += link_errors(libs, targets, rank)

    if args.report:
        print("module order:", " ".join(order))
        for m in order:
            deps = sorted(uses[m], key=rank.get)
            print(f"  {m:10s} uses {' '.join(deps) or '-'}; raw MPI: {mpi_count[m]} uses, "
                  f"{mpi_calls[m]} calls")
    for e in errors:
        print(e)
    print(f"check_layers: {len(files)} files, {len(order)} modules"
          f"{f', {len(libs)} libraries' if libs else ''}, {len(errors)} problem(s)")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
