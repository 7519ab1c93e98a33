#!/usr/bin/python3
"""rms change of the top wall's vertical force between consecutive windows of length T, over its mean."""
import sys, h5py, numpy as np
for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        o = f["observables"]
        g = o["shear/gamma/value"][()]
        t = o["shear/gamma/time"][()]
        dt = (t[-1] - t[0]) / (len(t) - 1)
        fy = np.abs(o["walls/top/force/value"][()][:, 1])
        sel = (g >= 0.2) & (g <= 0.26)
        fy = fy[sel]
        row = [f"dt={dt:g}"]
        for T in (5e-5, 1e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2):
            k = int(round(T / dt))
            if k < 1 or abs(k * dt - T) > 1e-9: continue
            m = fy[: len(fy) // k * k].reshape(-1, k).mean(1)
            row.append(f"T={T:g}:{np.sqrt(np.mean(np.diff(m)**2))/m.mean()*100:.1f}%")
        print(" ".join(row))
