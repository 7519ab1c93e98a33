import sys, json
sys.path.insert(0, '/work/main/tools')
import numpy as np, talus_h5
out = {}
for dt in ("0.0005", "0.0001"):
    h5 = f"runs/thesis_dt{dt}/shear.h5"
    with talus_h5.open_file(h5) as f:
        gamma = f[talus_h5.observable_path("gamma", "shear")][()]
        t = f[talus_h5.observable_path("gamma", "shear", "time")][()]
        fy = np.abs(f[talus_h5.wall_observable_path("top", "force")][()][:, 1])
    sel = gamma >= 0.1
    fy, t = fy[sel], t[sel]
    d = float(dt)
    row = {}
    for T in (0.005, 0.01, 0.025, 0.05, 0.1):
        k = max(1, int(round(T / d)))
        n = len(fy) // k
        m = fy[: n * k].reshape(n, k).mean(axis=1)
        row[f"{T*1e3:g}ms"] = float(np.sqrt(np.mean(np.diff(m) ** 2)) / np.mean(m))
    out[dt] = row
    print(dt, {k: round(v, 4) for k, v in row.items()})
print("ratio 1e-4/5e-4", {k: round(out["0.0001"][k] / out["0.0005"][k], 3) for k in out["0.0005"]})
json.dump(out, open("wallwin_thesis.json", "w"), indent=1)
