import h5py, numpy as np, sys, glob
def pip_dist(poly, pts):
    # signed: >0 outside distance; inside -> negative (approx: -dist)
    from matplotlib.path import Path
    inside = Path(poly).contains_points(pts)
    # distance to polygon edges
    a = poly; b = np.roll(poly, -1, axis=0)
    d = np.full(len(pts), np.inf)
    for p, q in zip(a, b):
        e = q - p; L2 = e @ e
        t = np.clip(((pts - p) @ e) / L2, 0, 1)
        c = p + t[:, None] * e
        d = np.minimum(d, np.linalg.norm(pts - c, axis=1))
    return np.where(inside, -d, d)
sample = sys.argv[1]
s = h5py.File(sample, 'r')
L = s['membrane_left'][:]; R = s['membrane_right'][:]
memb = set(L) | set(R) | set(s['loose_left'][:]) | set(s['loose_right'][:])
for run in sys.argv[2:]:
    f = h5py.File(run, 'r')
    pos = f['particles/disks/position/value']; steps = f['particles/disks/position/step'][:]
    r = f['particles/disks/radius'][:]
    ids = f['particles/disks/id'][:]
    assert (ids == np.arange(len(ids))).all()
    inner = np.array([i for i in range(len(r)) if i not in memb])
    eps1 = f['observables/biaxial/eps1/value'][:]; est = f['observables/biaxial/eps1/step'][:]
    wall_top = f['observables/walls/top/position/value'][:]; wst = f['observables/walls/top/position/step'][:] if 'step' in f['observables/walls/top/position'] else f['observables/biaxial/eps1/step'][:]
    out = []
    for k, st in enumerate(steps):
        x = pos[k]
        ytop = f['parameters/walls/top/points'][0, 1] + np.interp(st, wst, wall_top[:, 1])
        yfl = f['parameters/walls/floor/points'][0, 1]
        left = x[L]; right = x[R]
        # order left bottom->top, right top->bottom
        left = left[np.argsort(left[:, 1])] if False else left
        if left[0, 1] > left[-1, 1]: left = left[::-1]
        if right[0, 1] < right[-1, 1]: right = right[::-1]
        poly = np.vstack([[left[0, 0], yfl], left, [left[-1, 0], ytop], [right[0, 0], ytop], right, [right[-1, 0], yfl]])
        d = pip_dist(poly, x[inner]) - r[inner]
        n = int((d > 0).sum())
        out.append((int(st), float(np.interp(st, est, eps1)), n, float(d.max())))
    print(run, ' '.join(f'[{st} e1={e:.3f} out={n} max={m:.2f}]' for st, e, n, m in out))
