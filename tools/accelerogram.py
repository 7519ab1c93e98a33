#!/usr/bin/python3
"""Synthetic accelerograms for [landslide.earthquake] (docs/input.md), as `t, a_x, a_y` rows.

    tools/accelerogram.py ricker  --pga 2.5 --frequency 1.0 --peak-time 3.0 --duration 8 OUT.csv
    tools/accelerogram.py sine    --pga 2.5 --frequency 1.0 --cycles 4 --duration 8 OUT.csv
    tools/accelerogram.py pulse   --pga 4.0 --start 0.2 --length 0.5 --duration 2 OUT.csv

`ricker`: a Ricker wavelet a(t) = A (1 - 2 u) exp(-u), u = (pi f (t - t_p))^2, the usual
synthetic ground motion of a single dominant frequency f; `sine`: `cycles` periods of
A sin(2 pi f t) under a Hann taper (zero at both ends, no residual velocity spike); `pulse`:
the rectangular pulse of Newmark's analysis. A is the peak ground acceleration (m/s^2); the
motion is horizontal (a_y = 0) unless --vertical R adds a_y = R a_x. Sampled at --dt (default
0.005 s, 200 Hz). --direction -1 flips a_x (the inertial force -m a then points to +x).
Writes a header line and one row per sample; prints the record's peak and its integral
(the ground velocity at the end, m/s).
"""
import argparse
import math
import sys


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("kind", choices=["ricker", "sine", "pulse"])
    ap.add_argument("out")
    ap.add_argument("--pga", type=float, required=True, help="peak acceleration (m/s^2)")
    ap.add_argument("--frequency", type=float, default=1.0, help="Hz (ricker, sine)")
    ap.add_argument("--peak-time", type=float, default=None, help="s (ricker; default 1.5/f)")
    ap.add_argument("--cycles", type=float, default=4.0, help="periods (sine)")
    ap.add_argument("--start", type=float, default=0.0, help="s (pulse, sine)")
    ap.add_argument("--length", type=float, default=0.5, help="s (pulse)")
    ap.add_argument("--duration", type=float, required=True, help="s: the record's length")
    ap.add_argument("--dt", type=float, default=0.005, help="s: the sampling interval")
    ap.add_argument("--direction", type=float, default=1.0, choices=[1.0, -1.0])
    ap.add_argument("--vertical", type=float, default=0.0, help="a_y = this x a_x")
    a = ap.parse_args(argv)
    if not (a.pga > 0 and a.duration > 0 and a.dt > 0 and a.frequency > 0):
        print("accelerogram: --pga, --duration, --dt and --frequency must be > 0", file=sys.stderr)
        return 2
    n = int(round(a.duration / a.dt)) + 1
    tp = a.peak_time if a.peak_time is not None else 1.5 / a.frequency

    def acc(t):
        if a.kind == "ricker":
            u = (math.pi * a.frequency * (t - tp)) ** 2
            return a.pga * (1 - 2 * u) * math.exp(-u)
        if a.kind == "sine":
            length = a.cycles / a.frequency
            s = t - a.start
            if s < 0 or s > length:
                return 0.0
            return a.pga * math.sin(2 * math.pi * a.frequency * s) * math.sin(math.pi * s / length) ** 2
        return a.pga if a.start <= t <= a.start + a.length else 0.0

    rows = []
    for k in range(n):
        t = k * a.dt
        ax = a.direction * acc(t)
        rows.append((t, ax, a.vertical * ax))
    if a.kind == "pulse":  # the jumps within 0.1 ms, so that linear interpolation keeps them
        eps = 1e-4
        rows = [(0.0, 0.0, 0.0), (a.start, 0.0, 0.0), (a.start + eps, a.direction * a.pga, a.vertical * a.direction * a.pga),
                (a.start + a.length, a.direction * a.pga, a.vertical * a.direction * a.pga),
                (a.start + a.length + eps, 0.0, 0.0), (a.duration, 0.0, 0.0)]
    with open(a.out, "w") as f:
        f.write("t, a_x, a_y\n")
        for t, ax, ay in rows:
            f.write(f"{t:.6g}, {ax:.9g}, {ay:.9g}\n")
    peak = max(abs(r[1]) for r in rows)
    vel = sum(0.5 * (rows[k][1] + rows[k + 1][1]) * (rows[k + 1][0] - rows[k][0])
              for k in range(len(rows) - 1))
    print(f"accelerogram: wrote {a.out}: {len(rows)} samples over {rows[-1][0]:g} s, "
          f"peak {peak:.4g} m/s^2, final ground velocity {vel:.3g} m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
