"""Share of the top wall's force carried by the membranes' anchored end disks, per frame."""
import h5py, numpy as np, sys
s = h5py.File(sys.argv[1], 'r')
L = s['membrane_left'][:]; R = s['membrane_right'][:]
top_ends = {int(L[-1]), int(R[-1])}; floor_ends = {int(L[0]), int(R[0])}
for run in sys.argv[2:]:
    f = h5py.File(run, 'r')
    fr = f['contacts/frames']
    rows = []
    for k in fr:
        g = fr[k]; bi = g['body_i'][:]; bj = g['body_j'][:]; F = g['force'][:]; n = g['normal'][:]
        top = (bj < 0) & (n[:, 1] < -0.5)
        ftop = F[top, 1].sum()
        anc = [float(F[m, 1]) for m in np.nonzero(top)[0] if int(bi[m]) in top_ends]
        tens = sum(a for a in anc if a > 0); comp = sum(a for a in anc if a < 0)
        rows.append((k, ftop, tens, comp))
    print(run)
    for k, ftop, tens, comp in rows:
        print(f"  frame {k}: top force {ftop:.4g} N/m, anchors tension {tens:.3g} ({100*tens/abs(ftop):.1f} %), compression {comp:.3g} ({100*comp/abs(ftop):.1f} %)")
