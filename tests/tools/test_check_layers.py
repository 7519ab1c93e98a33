"""tools/check_layers.py on small fake trees: it passes a clean tree and fails, naming the file,
the line and the two modules, on a wrong-way include, raw MPI outside the MPI modules, a folder
that is not a module, an extra file with a wrong-way include, CMake links that do not match
the includes, and (with --lib, on two tiny archives built here) a call into a module that is
not linked."""

import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
SCRIPT = os.path.join(REPO, "tools", "check_layers.py")
ORDER = ["--order", "low,mid,high", "--mpi", "mid"]

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def run(*args):
    p = subprocess.run([sys.executable, "-B", SCRIPT, *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def write(root, rel, text):
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


def clean_tree(root):
    write(root, "include/talus/low/a.hpp", "#pragma once\n// MPI_Allreduce in a comment\n")
    write(root, "src/low/a.cpp", '#include "talus/low/a.hpp"\nconst char* s = "MPI_COMM";\n')
    write(root, "include/talus/mid/b.hpp", '#pragma once\n#include <mpi.h>\n#include "talus/low/a.hpp"\n')
    write(root, "src/mid/b.cpp", '#include "talus/mid/b.hpp"\nint f() { return MPI_SUCCESS; }\n')
    write(root, "src/high/c.cpp", '#include "talus/low/a.hpp"\n#include "talus/mid/b.hpp"\n')


with tempfile.TemporaryDirectory() as tmp:
    # A clean tree passes (MPI in a comment or a string is not a call).
    root = os.path.join(tmp, "clean")
    clean_tree(root)
    rc, out = run("--root", root, *ORDER)
    check(rc == 0, f"clean tree: exit {rc}, output:\n{out}")
    check("0 problem(s)" in out, f"clean tree: no count of problems:\n{out}")

    # A wrong-way include fails with file:line and both modules.
    root = os.path.join(tmp, "wrong_way")
    clean_tree(root)
    write(root, "src/low/bad.cpp", '#include "talus/low/a.hpp"\n\n#include "talus/high/c.hpp"\n')
    rc, out = run("--root", root, *ORDER)
    check(rc == 1, f"wrong-way include: exit {rc}, output:\n{out}")
    check("src/low/bad.cpp:3: wrong-way include: low -> high" in out,
          f"wrong-way include: not named as file:line and modules:\n{out}")

    # A header of a lower module including a higher one fails too.
    root = os.path.join(tmp, "wrong_way_header")
    clean_tree(root)
    write(root, "include/talus/low/d.hpp", '#pragma once\n#include "talus/mid/b.hpp"\n')
    rc, out = run("--root", root, *ORDER)
    check(rc == 1 and "include/talus/low/d.hpp:2: wrong-way include: low -> mid" in out,
          f"wrong-way header include: exit {rc}, output:\n{out}")

    # Raw MPI outside the MPI modules fails: a call and the header.
    root = os.path.join(tmp, "mpi")
    clean_tree(root)
    write(root, "src/high/m.cpp", "#include <mpi.h>\nvoid g() { MPI_Barrier(MPI_COMM_WORLD); }\n")
    rc, out = run("--root", root, *ORDER)
    check(rc == 1, f"raw MPI: exit {rc}, output:\n{out}")
    check("src/high/m.cpp:1: raw MPI in high (#include <mpi.h>)" in out,
          f"raw MPI: <mpi.h> not named:\n{out}")
    check("src/high/m.cpp:2: raw MPI in high (MPI_Barrier, MPI_COMM_WORLD)" in out,
          f"raw MPI: the call not named:\n{out}")

    # A folder that is not a module of the order fails; so does an unknown module included.
    root = os.path.join(tmp, "unknown")
    clean_tree(root)
    write(root, "src/extra/e.cpp", "int e;\n")
    write(root, "src/mid/u.cpp", '#include "talus/nowhere/x.hpp"\n')
    rc, out = run("--root", root, *ORDER)
    check(rc == 1 and "folder 'extra' is not a module" in out,
          f"unknown folder: exit {rc}, output:\n{out}")
    check("src/mid/u.cpp:1: mid includes 'nowhere'" in out, f"unknown include:\n{out}")

    # An extra file given on the command line is checked with the tree: here the real tree
    # (order and MPI list from its CMakeLists.txt) with a fake prep file including io.
    fake = write(tmp, "extra/src/prep/fake.cpp", '// fake\n#include "talus/io/h5md_writer.hpp"\n')
    rc, out = run("--root", REPO, fake)
    check(rc == 1, f"extra file: exit {rc}, output:\n{out}")
    check(f"{fake}:2: wrong-way include: prep -> io" in out, f"extra file: not named:\n{out}")

    # CMake links must match the includes: a missing and a spare USES both fail.
    root = os.path.join(tmp, "cmake")
    clean_tree(root)
    write(root, "CMakeLists.txt",
          "set(TALUS_MODULES low mid high)\nset(TALUS_MPI_MODULES mid)\n"
          "talus_module(low)\ntalus_module(mid USES low high)\n"
          "talus_module(high EXECUTABLE prog USES mid)\n")
    rc, out = run("--root", root)
    check(rc == 1, f"cmake links: exit {rc}, output:\n{out}")
    check("talus_module(mid) lists high in USES" in out, f"cmake links: spare use:\n{out}")
    check("talus_module(high) does not list low in USES" in out,
          f"cmake links: missing use:\n{out}")
    write(root, "CMakeLists.txt",
          "set(TALUS_MODULES low mid high)  # order\nset(TALUS_MPI_MODULES mid)\n"
          "talus_module(low)\ntalus_module(mid USES low)\n"
          "talus_module(high EXECUTABLE prog USES low mid)\n")
    rc, out = run("--root", root)
    check(rc == 0, f"cmake links, matching: exit {rc}, output:\n{out}")

    # --lib: a library calling a symbol defined only in a module it does not link fails.
    cc = shutil.which("cc") or shutil.which("gcc")
    ar = shutil.which("ar")
    if cc and ar:
        root = os.path.join(tmp, "libs")
        clean_tree(root)
        write(root, "CMakeLists.txt",
              "set(TALUS_MODULES low mid high)\nset(TALUS_MPI_MODULES mid)\n"
              "talus_module(low)\ntalus_module(mid USES low)\n"
              "talus_module(high EXECUTABLE prog USES low mid)\n")

        def archive(name, code):
            src = write(tmp, f"obj/{name}.c", code)
            obj = src[:-2] + ".o"
            lib = os.path.join(tmp, "obj", f"lib{name}.a")
            subprocess.run([cc, "-c", src, "-o", obj], check=True)
            subprocess.run([ar, "rcs", lib, obj], check=True)
            return lib

        low_ok = archive("low_ok", "int low_f(void) { return 1; }\n")
        low_bad = archive("low_bad", "int mid_f(void);\nint low_f(void) { return mid_f(); }\n")
        mid = archive("mid", "int low_f(void);\nint mid_f(void) { return low_f(); }\n")
        rc, out = run("--root", root, "--lib", f"low={low_ok}", "--lib", f"mid={mid}")
        check(rc == 0, f"libs, downward calls only: exit {rc}, output:\n{out}")
        rc, out = run("--root", root, "--lib", f"low={low_bad}", "--lib", f"mid={mid}")
        check(rc == 1 and "low calls mid_f, defined in mid, which talus_low does not link" in out,
              f"libs, a wrong-way call: exit {rc}, output:\n{out}")
    else:
        print("no cc/ar: the --lib case is not checked")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("all checks passed")
