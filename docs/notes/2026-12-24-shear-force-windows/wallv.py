#!/usr/bin/python3
import sys, h5py, numpy as np
for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        o = f["observables"]
        g = o["shear/gamma/value"][()]
        t = o["shear/gamma/time"][()]
        dt = (t[-1] - t[0]) / (len(t) - 1)
        y = o["walls/top/position/value"][()][:, 1]
        ke = o["kinetic_energy/value"][()]
        sel = (g >= 0.2) & (g <= 0.26)
        y = y[sel]; ke = ke[sel]
        row = [f"dt={dt:g}", f"KE={ke.mean():.4g}"]
        for T in (5e-4, 2.5e-3, 1e-2, 2.5e-2):
            k = int(round(T / dt))
            yy = y[::k]
            v = np.diff(yy) / (k * dt)
            row.append(f"T={T:g}: v_rms={v.std()*1e3:.2f}mm/s")
        print(" ".join(row))
