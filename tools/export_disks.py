#!/usr/bin/python3
"""Exports one frame of a talus output file as a disk file ("x y radius material" lines)
that a scene can read back with [[disk_file]] — e.g. to reuse a settled sample.

usage: /usr/bin/python3 tools/export_disks.py RUN.h5 OUT.txt [--frame K] (default: last frame)
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("out")
    ap.add_argument("--frame", type=int, default=-1)
    a = ap.parse_args()
    with talus_h5.Run(a.run) as run:
        n = run.n_frames
        k = a.frame if a.frame >= 0 else n - 1
        if not 0 <= k < n:
            sys.exit(f"export_disks: frame {a.frame} out of range (the file has {n} frames)")
        f = run.frame(k)
        st = run.static()
        names = run.parameters().get("materials", [])
        if isinstance(names, str):
            names = [names]
        pos, rad, mat = f["position"], st["radius"], st["material"]
        tmp = a.out + ".tmp"
        with open(tmp, "w") as out:
            out.write(f"# exported from {a.run}, frame {k} (step {f['step']})\n")
            out.write("# x y radius material\n")
            for p, r, m in zip(pos, rad, mat):
                name = names[int(m)] if int(m) < len(names) else ""
                out.write(f"{p[0]!r} {p[1]!r} {r!r} {name}\n")
        os.replace(tmp, a.out)
    print(f"export_disks: wrote {len(rad)} disks to {a.out}")


if __name__ == "__main__":
    main()
