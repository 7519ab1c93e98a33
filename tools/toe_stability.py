#!/usr/bin/python3
"""Limit equilibrium of a landslide cross-section's toe (thesis chapter 5, issue 18).

    tools/toe_stability.py CROSS_SECTION.geojson [--water 0 22.5 ...] [--nu 0.835]
                           [--density 2600] [--layer-phi 38.5] [--layer-c 88e3 |
                           --layer-peak SIGMA1 P [SIGMA1 P]]
                           [--sr-phi 16.7] [--sr-c 30e3] [--bf-phi 35] [--bf-c 70e3]
                           [--no-ramps] [--factor-sr] [--critical] [--capacity C]
                           [--json OUT.json]
    tools/toe_stability.py --self-test

Reads a cross-section made by tools/cross_section.py (the mass: the union of the layers, a
convex polygon for a monocline; SR, BF and their dip) and prints, for each water level h_w
(m above SR, the table parallel to it; buoyancy nu gamma_w cos(theta) per m^2 of the
submerged part, the solid fraction's V gamma_w cos(theta) of talus and of the thesis's
eq. 5.9):

1. the infinite-slope factor of safety on SR, with and without SR's cohesion;
2. the toe's **demand** D = W sin(theta) - tan(phi_SR) (W cos(theta) - U) - c_SR L_SR: the
   force along the bedding that the toe must carry so that the slab stands on SR, with SR's
   cohesion and without it ("brittle": SR's bonds break after a slip of eps_t r = 2-8 cm,
   measured: in the full slope's hold 733 of its 757 bonds broke in sliding; the thesis's
   eq. 5.10, T_SR = mu_SR N'_SR, has SR at its friction limit in the static phase too);
3. the toe's **capacity** by two limit-equilibrium estimates of the monocline's strength
   (the thesis: "la stabilité du monoclinal est assurée par la butée frontale et par la
   résistance en compression du monoclinal"):
   - "compression": the Rankine passive resistance of the slab across its thickness H,
     sigma_1 = K_p sigma_3' + 2 c sqrt(K_p) with sigma_3' the effective weight normal to the
     bedding (gamma z cos(theta), less the buoyancy below the table), integrated over H;
     principal axes along and across the bedding, so the frictional interlayer contacts
     carry no shear in it;
   - two-wedge mechanisms, each with a factor of safety F on the toe's strengths (BF, the
     layers' material; SR at its strength, the demand's: `--factor-sr` divides SR's by F
     too, the classical global F): an active slab sliding down SR pushes a passive block across an
     inter-wedge plane; the passive block either slides up BF (the plane through SR's lower
     end, its tilt searched) or rides up a ramp cut through the layers (from SR at a
     distance a above the toe, at an angle alpha to the bedding, up to the free surface;
     a, alpha and the plane's tilt searched); the inter-wedge plane, a cut through the
     cemented layers, mobilises the material's strength; the smallest F over the searched
     mechanisms is reported, with the mechanism. For a rigid-block mechanism the passive
     block moves along its base and the active one along SR; their relative motion is along
     the plane, which sets the sense of its shear. SR is brittle in these (no cohesion).
     Not modelled: a thrust stepping along the cohesionless interfaces between layers
     (flats), which the simulations show (docs/notes/2026-12-24-full-slope-stability.md).
   The factor of safety of the toe is capacity / demand for "compression" and F for the
   wedges.

`--critical` adds the water level at which the smallest of these (SR brittle) is 1;
`--capacity C` a toe capacity measured in a run (N/m; tools/slope_hold.py --series: the
slab's axial force near the toe where it saturates), its factor C / brittle demand and the
water level at which the two are equal. docs/notes/2026-12-24-full-slope-stability.md has
the numbers for the shipped and alternative cross-sections.

Strengths default to the thesis's Tables 5.1 (layers, peak: phi* 38.5 deg, c 88 kN/m) and 5.2
(SR: 16.7 deg, 30 kPa; BF: 35 deg, 70 kPa); the unit weight is nu rho g with the prepared
slopes' bulk packing fraction nu = 0.835 and rho = 2600 kg/m^3. 2D: forces per metre of
width (N/m), stresses in Pa = N/m^2 (the thesis's "kN/m" of Table 5.1 is the same number).
Plain Python (no numpy).
"""
import argparse
import json
import math
import sys

GAMMA_W = 9810.0  # N/m^3, the scenes' unit_weight of water


# ---- plane geometry ------------------------------------------------------------------------
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def unit(a):
    n = math.hypot(*a)
    return (a[0] / n, a[1] / n)


def area(poly):
    return 0.5 * sum(cross(poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly)))


def clip(poly, point, normal):
    """The part of a convex polygon where (x - point) . normal >= 0 (Sutherland-Hodgman)."""
    out = []
    for i in range(len(poly)):
        p, q = poly[i], poly[(i + 1) % len(poly)]
        dp, dq = dot(sub(p, point), normal), dot(sub(q, point), normal)
        if dp >= 0:
            out.append(p)
        if (dp >= 0) != (dq >= 0):
            s = dp / (dp - dq)
            out.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
    return out if len(out) >= 3 and abs(area(out)) > 1e-9 else []


def chord(poly, start, direction):
    """Length from `start` (inside or on the convex polygon) along `direction` to its edge."""
    best = math.inf
    for i in range(len(poly)):
        p, q = poly[i], poly[(i + 1) % len(poly)]
        e = sub(q, p)
        den = cross(direction, e)
        if abs(den) < 1e-12:
            continue
        w = sub(p, start)
        s, u = cross(w, e) / den, cross(w, direction) / den
        if s > 1e-9 and -1e-9 <= u <= 1 + 1e-9:
            best = min(best, s)
    return best


def convex_hull(points):
    pts = sorted(set(points))
    if len(pts) < 3:
        return pts
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(sub(lower[-1], lower[-2]), sub(p, lower[-2])) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(sub(upper[-1], upper[-2]), sub(p, upper[-2])) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


# ---- the cross-section -------------------------------------------------------------------
class Section:
    """The mass (convex union of the layers, counter-clockwise), SR and BF of a cross-section."""

    def __init__(self, doc):
        lines, rings = {}, []
        for f in doc["features"]:
            role, geom = f["properties"]["role"], f["geometry"]
            if role == "layer":
                rings.append([tuple(p[:2]) for p in geom["coordinates"][0][:-1]])
            elif geom["type"] == "LineString":
                lines[role] = [tuple(p[:2]) for p in geom["coordinates"]]
        self.mass = convex_hull([p for r in rings for p in r])
        union = sum(abs(area(r)) for r in rings)
        if abs(area(self.mass) - union) > 1e-6 * union:
            sys.exit("toe_stability: the layers' union is not convex (not a monocline)")
        self.sr = lines["rupture_surface"]
        self.bf = lines["frontal_buttress"]
        if len(self.sr) != 2 or len(self.bf) != 2:
            sys.exit("toe_stability: SR and BF must be straight segments")
        self.head, self.toe = self.sr
        self.t_sr = unit(sub(self.toe, self.head))          # down the slope
        if self.t_sr[1] > 0:
            sys.exit("toe_stability: SR must descend from its first point to its last")
        self.n_sr = (-self.t_sr[1], self.t_sr[0])           # up, into the mass
        self.theta = math.atan2(-self.t_sr[1], self.t_sr[0])
        self.bf_top = self.bf[1]
        self.t_bf = unit(sub(self.bf[1], self.bf[0]))       # up the buttress
        self.n_bf = (-self.t_bf[1], self.t_bf[0])
        self.l_sr = math.hypot(*sub(self.toe, self.head))
        self.l_bf = math.hypot(*sub(self.bf[1], self.bf[0]))
        # Thickness across the bedding at the head: the mass's extent along n_sr there.
        self.thickness = chord(self.mass, self.head, self.n_sr)

    def submerged(self, poly, h_w):
        """The part of `poly` below the water table h_w above SR (parallel to it)."""
        if h_w <= 0 or not poly:
            return 0.0
        top = (self.head[0] + h_w * self.n_sr[0], self.head[1] + h_w * self.n_sr[1])
        part = clip(poly, top, (-self.n_sr[0], -self.n_sr[1]))
        return abs(area(part)) if part else 0.0


class Strength:
    def __init__(self, phi_deg, c):
        self.tan = math.tan(math.radians(phi_deg))
        self.c = c


def body_force(sec, poly, gamma, nu, h_w):
    """Weight and buoyancy of a block (N/m)."""
    w = gamma * abs(area(poly))
    u = nu * GAMMA_W * math.cos(sec.theta) * sec.submerged(poly, h_w)
    return (u * sec.n_sr[0], -w + u * sec.n_sr[1]), w, u


def solve2(a11, a12, a21, a22, b1, b2):
    det = a11 * a22 - a12 * a21
    if abs(det) < 1e-300:
        return None
    return ((b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det)


# ---- the demand on the toe and the infinite slope ------------------------------------------
def slab_demand(sec, gamma, nu, h_w, sr, with_cohesion):
    """Force along the bedding (N/m) the toe must carry for the mass upslope of SR's lower end
    to stand on SR at its strength (the mass beyond the toe, above BF, excluded)."""
    slab = clip(sec.mass, sec.toe, (-sec.t_sr[0], -sec.t_sr[1]))
    b, w, u = body_force(sec, slab, gamma, nu, h_w)
    n = -dot(b, sec.n_sr)
    return (dot(b, sec.t_sr) - sr.tan * n - (sr.c * sec.l_sr if with_cohesion else 0.0), w, u)


def infinite_slope_fs(sec, gamma, nu, h_w, sr, with_cohesion):
    h, th = sec.thickness, sec.theta
    hw = min(max(h_w, 0.0), h)
    n_eff = gamma * h * math.cos(th) - nu * GAMMA_W * math.cos(th) * hw
    return (sr.tan * n_eff + (sr.c if with_cohesion else 0.0)) / (gamma * h * math.sin(th))


def compression_capacity(sec, gamma, nu, h_w, layer, n=2000):
    """Rankine passive resistance of the slab across its thickness (N/m): integral over the
    depth z below the free surface of K_p sigma_3'(z) + 2 c sqrt(K_p)."""
    h, th = sec.thickness, sec.theta
    phi = math.atan(layer.tan)
    kp = (1 + math.sin(phi)) / (1 - math.sin(phi))
    total = 0.0
    for i in range(n):
        z = (i + 0.5) * h / n
        s3 = gamma * z * math.cos(th) - nu * GAMMA_W * math.cos(th) * max(0.0, z - (h - h_w))
        total += (kp * max(s3, 0.0) + 2 * layer.c * math.sqrt(kp)) * h / n
    return total


# ---- two-wedge mechanisms ------------------------------------------------------------------
def wedge_fs(sec, gamma, nu, h_w, foot, plane_dir, base_dir, base, base_len, passive, sr,
             layer, rough, factor_sr=False):
    """Factor of safety of one two-wedge mechanism, or None when it is not admissible.

    foot: the point on SR where the active block's base ends and the inter-wedge plane starts;
    plane_dir: the plane's direction from the foot up through the mass; base_dir: the passive
    block's motion (up its base), base: its strength, base_len: its length; passive: its
    polygon."""
    m = (plane_dir[1], -plane_dir[0])                 # plane normal, towards the toe
    if dot(m, sec.t_sr) < 0:
        m = (-m[0], -m[1])
    active = clip(sec.mass, foot, (-m[0], -m[1]))
    if not active or not passive:
        return None
    l_a = math.hypot(*sub(foot, sec.head))
    l_i = chord(sec.mass, foot, plane_dir)
    b_a, _, _ = body_force(sec, active, gamma, nu, h_w)
    b_p, _, _ = body_force(sec, passive, gamma, nu, h_w)
    # Relative motion of the passive block along the plane (speeds s_a = 1, s_p from
    # compatibility: (s_p base_dir - t_sr) . m = 0).
    bm = dot(base_dir, m)
    if bm <= 1e-9:
        return None                                    # the passive block cannot be pushed
    s_p = dot(sec.t_sr, m) / bm
    rel = sub((s_p * base_dir[0], s_p * base_dir[1]), sec.t_sr)
    shat = unit(rel) if math.hypot(*rel) > 1e-12 else (0.0, 0.0)
    t_sr, n_sr, n_b = sec.t_sr, sec.n_sr, (-base_dir[1], base_dir[0])
    if dot(n_b, sub(passive_centroid(passive), foot)) < 0:
        n_b = (-n_b[0], -n_b[1])

    def push(f):
        """(E needed by the active block, E the passive one gives) at factor f; force on the
        passive block from the active one Q = E m - S shat, S = (E tan_i + c_i l_i)/f; SR at
        its strength unless factor_sr (then f divides it too)."""
        ti, ci = (layer.tan / f, layer.c * l_i / f) if rough else (0.0, 0.0)
        qe = (m[0] - ti * shat[0], m[1] - ti * shat[1])     # Q per unit E
        q0 = (-ci * shat[0], -ci * shat[1])                 # Q at E = 0
        # Active: b_a + N n_sr - (N tan_sr + c_sr l_a)/f t_sr - (E qe + q0) = 0.
        fs = f if factor_sr else 1.0
        ts, cs = sr.tan / fs, sr.c * l_a / fs
        col_n = (n_sr[0] - ts * t_sr[0], n_sr[1] - ts * t_sr[1])
        rhs = (-b_a[0] + cs * t_sr[0] + q0[0], -b_a[1] + cs * t_sr[1] + q0[1])
        sa = solve2(col_n[0], -qe[0], col_n[1], -qe[1], rhs[0], rhs[1])
        # Passive: b_p + N n_b - (N tan_b + c_b l_b)/f base_dir + E qe + q0 = 0.
        tb, cb = base.tan / f, base.c * base_len / f
        col_p = (n_b[0] - tb * base_dir[0], n_b[1] - tb * base_dir[1])
        rhs_p = (-b_p[0] + cb * base_dir[0] - q0[0], -b_p[1] + cb * base_dir[1] - q0[1])
        sp = solve2(col_p[0], qe[0], col_p[1], qe[1], rhs_p[0], rhs_p[1])
        if sa is None or sp is None:
            return None
        return sa, sp

    def residual(f):
        """Capacity of the passive block less the active block's need, at factor f; the
        passive block is locked (no push moves it: infinite capacity) when its limit needs a
        negative base reaction or a pull."""
        r = push(f)
        if r is None:
            return None
        (n_a, e_a), (n_p, e_p) = r
        if n_p < 0 or e_p < 0:
            return math.inf, n_a, n_p, e_a
        return e_p - e_a, n_a, n_p, e_a

    lo, hi = 0.02, 50.0
    r_lo, r_hi = residual(lo), residual(hi)
    if r_lo is None or r_hi is None:
        return None
    if r_hi[0] > 0:
        return math.inf                                # stronger than F = 50: locked
    if r_lo[0] < 0:
        return lo
    for _ in range(50):
        mid = math.sqrt(lo * hi)
        r = residual(mid)
        if r is None:
            return None
        if r[0] > 0:
            lo = mid
        else:
            hi = mid
    _, n_a, _, e = residual(hi)
    if n_a < 0 or e < 0:
        return None
    return hi


def passive_centroid(poly):
    return (sum(p[0] for p in poly) / len(poly), sum(p[1] for p in poly) / len(poly))


def rotate(v, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def buttress_mechanisms(sec, gamma, nu, h_w, sr, bf, layer, rough, factor_sr):
    """The toe block slides up BF; the inter-wedge plane through SR's lower end, tilted by
    psi from SR's normal (psi > 0: leaning down the slope)."""
    best = (math.inf, None)
    for psi10 in range(-850, 601, 25):
        psi = psi10 / 10
        d = rotate(sec.n_sr, -psi)
        m = (d[1], -d[0])
        if dot(m, sec.t_sr) < 0:
            m = (-m[0], -m[1])
        passive = clip(sec.mass, sec.toe, m)
        if not passive or chord(sec.mass, sec.toe, d) == math.inf:
            continue
        f = wedge_fs(sec, gamma, nu, h_w, sec.toe, d, sec.t_bf, bf, sec.l_bf, passive, sr,
                     layer, rough, factor_sr)
        if f is not None and f < best[0]:
            best = (f, {"kind": "up BF", "psi_deg": psi})
    return best


def ramp_mechanisms(sec, gamma, nu, h_w, sr, layer, rough, factor_sr):
    """A ramp through the layers from SR at `a` m above the toe, rising at alpha to the
    bedding to the free surface (not reaching BF); the inter-wedge plane from the same foot."""
    best = (math.inf, None)
    step = max(sec.l_sr / 300, 1.0)
    a = step
    while a < min(sec.l_sr, 1000.0):
        foot = (sec.toe[0] - a * sec.t_sr[0], sec.toe[1] - a * sec.t_sr[1])
        for alpha in range(4, 90, 2):
            rdir = rotate(sec.t_sr, alpha)
            l_r = chord(sec.mass, foot, rdir)
            end = (foot[0] + l_r * rdir[0], foot[1] + l_r * rdir[1])
            # The ramp must leave through the free surface, not through BF.
            if dot(sub(end, sec.toe), sec.t_sr) > 0 and \
               abs(cross(sub(end, sec.bf[0]), sec.t_bf)) < 1e-6 * sec.l_bf:
                continue
            above = clip(sec.mass, foot, (-rdir[1], rdir[0]))
            for psi in range(-70, 41, 10):
                d = rotate(sec.n_sr, -psi)
                if cross(rdir, d) <= 0:
                    continue
                m = (d[1], -d[0])
                if dot(m, sec.t_sr) < 0:
                    m = (-m[0], -m[1])
                passive = clip(above, foot, m) if above else []
                if not passive:
                    continue
                f = wedge_fs(sec, gamma, nu, h_w, foot, d, rdir, layer, l_r, passive, sr,
                             layer, rough, factor_sr)
                if f is not None and f < best[0]:
                    best = (f, {"kind": "ramp", "a_m": a, "alpha_deg": alpha, "psi_deg": psi,
                                "ramp_m": l_r})
        a += step
    return best


def toe_level(sec, gamma, nu, h_w, layer, sr, bf, ramps, factor_sr, capacity=None):
    """The estimates at one water level (a dict; forces in N/m); `capacity`, a toe capacity
    measured in a simulation (N/m), gives fs_measured = capacity / brittle demand."""
    brittle = Strength(math.degrees(math.atan(sr.tan)), 0.0)
    row = {"h_w": h_w}
    row["fs_infinite"] = infinite_slope_fs(sec, gamma, nu, h_w, sr, True)
    row["fs_infinite_no_c"] = infinite_slope_fs(sec, gamma, nu, h_w, sr, False)
    d_c, w, u = slab_demand(sec, gamma, nu, h_w, sr, True)
    d_0, _, _ = slab_demand(sec, gamma, nu, h_w, sr, False)
    row.update(weight=w, buoyancy=u, demand=d_c, demand_brittle=d_0)
    cap = compression_capacity(sec, gamma, nu, h_w, layer)
    row["compression"] = cap
    row["fs_compression"] = cap / d_c if d_c > 0 else math.inf
    row["fs_compression_brittle"] = cap / d_0 if d_0 > 0 else math.inf
    row["fs_bf"], row["mech_bf"] = buttress_mechanisms(sec, gamma, nu, h_w, brittle, bf, layer,
                                                       True, factor_sr)
    if ramps:
        row["fs_ramp"], row["mech_ramp"] = ramp_mechanisms(sec, gamma, nu, h_w, brittle, layer,
                                                           True, factor_sr)
    row["fs_toe"] = min(v for k, v in row.items()
                        if k in ("fs_compression_brittle", "fs_bf", "fs_ramp"))
    if capacity is not None:
        row["fs_measured"] = capacity / d_0 if d_0 > 0 else math.inf
    return row


def analyse(doc, water, gamma, nu, layer, sr, bf, ramps=True, factor_sr=False, critical=False,
            capacity=None):
    """Every estimate at each water level; with `critical`, the water level at which the
    smallest brittle-SR factor of the toe is 1 (bisection, 0.1 m), and with a measured
    `capacity` (N/m) the level at which it equals the brittle demand."""
    sec = Section(doc)
    out = {"theta_deg": math.degrees(sec.theta), "thickness_m": sec.thickness,
           "sr_length_m": sec.l_sr, "bf_length_m": sec.l_bf,
           "bf_angle_deg": math.degrees(math.atan2(sec.t_bf[1], sec.t_bf[0])),
           "mass_area_m2": abs(area(sec.mass)), "levels": []}
    for h_w in water:
        out["levels"].append(toe_level(sec, gamma, nu, h_w, layer, sr, bf, ramps, factor_sr,
                                       capacity))
    if critical:
        def fs(h):
            return toe_level(sec, gamma, nu, h, layer, sr, bf, ramps, factor_sr)["fs_toe"]

        lo, hi = 0.0, sec.thickness
        if fs(lo) < 1:
            out["critical_h_w"] = 0.0
        elif fs(hi) >= 1:
            out["critical_h_w"] = math.inf
        else:
            while hi - lo > 0.1:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if fs(mid) >= 1 else (lo, mid)
            out["critical_h_w"] = 0.5 * (lo + hi)
    if critical and capacity is not None:
        def excess(h):                    # brittle demand less the measured capacity
            return slab_demand(sec, gamma, nu, h, sr, False)[0] - capacity

        lo, hi = 0.0, sec.thickness
        if excess(lo) > 0:
            out["critical_h_w_measured"] = 0.0
        elif excess(hi) <= 0:
            out["critical_h_w_measured"] = math.inf
        else:
            while hi - lo > 0.01:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if excess(mid) <= 0 else (lo, mid)
            out["critical_h_w_measured"] = 0.5 * (lo + hi)
    return out


def fmt(x):
    return "inf" if x == math.inf else f"{x:.3f}"


def report(res, name):
    print(f"{name}: SR dip {res['theta_deg']:.2f} deg, {res['sr_length_m']:.0f} m, thickness "
          f"{res['thickness_m']:.2f} m; BF at {res['bf_angle_deg']:.1f} deg over "
          f"{res['bf_length_m']:.1f} m; mass {res['mass_area_m2']:.0f} m^2")
    for r in res["levels"]:
        print(f"  h_w {r['h_w']:5.1f} m: infinite slope FS {fmt(r['fs_infinite'])} "
              f"({fmt(r['fs_infinite_no_c'])} without c_SR); toe demand "
              f"{r['demand'] / 1e6:.1f} MN/m ({r['demand_brittle'] / 1e6:.1f} brittle SR)")
        print(f"      toe (brittle SR): compression {r['compression'] / 1e6:.1f} MN/m, FS "
              f"{fmt(r['fs_compression_brittle'])} ({fmt(r['fs_compression'])} with c_SR); "
              f"up BF F {fmt(r['fs_bf'])} {r['mech_bf']}")
        if "fs_ramp" in r:
            print(f"      ramp F {fmt(r['fs_ramp'])} {r['mech_ramp']}")
        print(f"      smallest: {fmt(r['fs_toe'])}" +
              (f"; measured capacity: FS {fmt(r['fs_measured'])}" if "fs_measured" in r
               else ""))
    if "critical_h_w" in res:
        print(f"  the toe's smallest FS is 1 at h_w = {res['critical_h_w']:.1f} m")
    if "critical_h_w_measured" in res:
        print(f"  the measured capacity equals the brittle demand at h_w = "
              f"{res['critical_h_w_measured']:.1f} m")


def layer_from_peaks(pairs, phi_deg):
    """Mohr-Coulomb (phi* in degrees, c in N/m) from biaxial peaks [(sigma1, p), ...] (N/m):
    sigma1 = K_p p + 2 c sqrt(K_p); one pair takes phi_deg, two give both."""
    if len(pairs) == 2:
        (s_a, p_a), (s_b, p_b) = pairs
        kp = (s_b - s_a) / (p_b - p_a)
        phi_deg = math.degrees(math.asin((kp - 1) / (kp + 1)))
    sin = math.sin(math.radians(phi_deg))
    kp = (1 + sin) / (1 - sin)
    s_a, p_a = pairs[0]
    return phi_deg, (s_a - kp * p_a) / (2 * math.sqrt(kp))


def self_test():
    """Checks against closed forms: an infinite slope, a block up an incline."""
    import cross_section
    doc = cross_section.monocline(1500, 21, 5, 10, 30, 1000, 5, 50, 1, "t")
    sec = Section(doc)
    assert abs(math.degrees(sec.theta) - 21) < 1e-6 and abs(sec.thickness - 50) < 1e-5
    g = 0.835 * 2600 * 9.81
    sr = Strength(16.7, 30e3)
    fs = infinite_slope_fs(sec, g, 0.835, 0.0, sr, True)
    want = (g * 50 * math.cos(math.radians(21)) * sr.tan + 30e3) / (g * 50 * math.sin(
        math.radians(21)))
    assert abs(fs - want) < 1e-6 * want
    # The slab's demand with no water and no cohesion: W (sin - tan phi cos) of the slab.
    d0, w, _ = slab_demand(sec, g, 0.835, 0.0, sr, False)
    th = math.radians(21)
    assert abs(d0 - w * (math.sin(th) - sr.tan * math.cos(th))) < 1e-6 * w
    # Water: the buoyancy of a fully submerged slab is nu gamma_w cos(theta) H L.
    _, w, u = slab_demand(sec, g, 0.835, 60.0, sr, False)
    assert abs(u - 0.835 * GAMMA_W * math.cos(th) * w / g) < 1e-6 * u
    _, w, u = slab_demand(sec, g, 0.835, 25.0, sr, False)
    assert 0.49 * w / g < u / (0.835 * GAMMA_W * math.cos(th)) < 0.51 * w / g
    # Rankine without water: gamma cos K_p H^2 / 2 + 2 c sqrt(K_p) H.
    lay = Strength(38.5, 88e3)
    phi = math.radians(38.5)
    kp = (1 + math.sin(phi)) / (1 - math.sin(phi))
    cap = compression_capacity(sec, g, 0.835, 0.0, lay)
    want = g * math.cos(th) * kp * 50 ** 2 / 2 + 2 * 88e3 * math.sqrt(kp) * 50
    assert abs(cap - want) < 1e-6 * want, (cap, want)
    # Two biaxial peaks on a known envelope give it back.
    kp, c = (1 + math.sin(phi)) / (1 - math.sin(phi)), 88e3
    env = [(kp * p + 2 * c * math.sqrt(kp), p) for p in (0.25e6, 1e6)]
    phi2, c2 = layer_from_peaks(env, 0.0)
    assert abs(phi2 - 38.5) < 1e-9 and abs(c2 - c) < 1e-6, (phi2, c2)
    assert abs(layer_from_peaks(env[:1], 38.5)[1] - c) < 1e-6
    print("toe_stability: self-test passed")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cross_section", nargs="?")
    ap.add_argument("--water", type=float, nargs="+", default=[0.0, 22.5])
    ap.add_argument("--nu", type=float, default=0.835)
    ap.add_argument("--density", type=float, default=2600.0)
    ap.add_argument("--layer-phi", type=float, default=38.5)
    ap.add_argument("--layer-c", type=float, default=88e3)
    ap.add_argument("--layer-peak", type=float, nargs="+", metavar="SIGMA1 P",
                    help="the layers' strength from biaxial peaks: one pair sigma1 p (N/m) "
                         "gives c with --layer-phi, two pairs give phi and c")
    ap.add_argument("--sr-phi", type=float, default=16.7)
    ap.add_argument("--sr-c", type=float, default=30e3)
    ap.add_argument("--bf-phi", type=float, default=35.0)
    ap.add_argument("--bf-c", type=float, default=70e3)
    ap.add_argument("--no-ramps", action="store_true", help="skip the (slower) ramp search")
    ap.add_argument("--factor-sr", action="store_true",
                    help="the wedges' F divides SR's strength too (global F)")
    ap.add_argument("--critical", action="store_true",
                    help="also the water level at which the toe's smallest FS is 1")
    ap.add_argument("--capacity", type=float,
                    help="a toe capacity measured in a simulation (N/m): its FS, critical h_w")
    ap.add_argument("--json")
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    if a.self_test:
        self_test()
        return
    if not a.cross_section:
        ap.error("a cross-section file is needed")
    with open(a.cross_section) as f:
        doc = json.load(f)
    gamma = a.nu * a.density * 9.81
    if a.layer_peak:
        if len(a.layer_peak) not in (2, 4):
            ap.error("--layer-peak takes one or two pairs SIGMA1 P")
        pairs = list(zip(a.layer_peak[0::2], a.layer_peak[1::2]))
        sin = math.sin(math.radians(a.layer_phi))
        kp_0 = (1 + sin) / (1 - sin)
        for s1, p in pairs:        # against the envelope given (default: Table 5.1)
            s1_0 = kp_0 * p + 2 * a.layer_c * math.sqrt(kp_0)
            print(f"peak at p {p / 1e6:.3f} MN/m: sigma1 {s1 / 1e6:.3f} MN/m (phi "
                  f"{math.degrees(math.asin((s1 - p) / (s1 + p))):.2f} deg); the envelope "
                  f"{a.layer_phi:g} deg, {a.layer_c / 1e3:g} kN/m gives {s1_0 / 1e6:.3f} MN/m "
                  f"(phi {math.degrees(math.asin((s1_0 - p) / (s1_0 + p))):.2f} deg): "
                  f"deviator ratio {(s1 - p) / (s1_0 - p):.3f}")
        a.layer_phi, a.layer_c = layer_from_peaks(pairs, a.layer_phi)
        print(f"layers: phi* {a.layer_phi:.2f} deg, c {a.layer_c / 1e3:.1f} kN/m from the peaks "
              + ", ".join(f"sigma1 {s1 / 1e6:.3f} MN/m at p {p / 1e6:.3f} MN/m"
                          for s1, p in pairs))
    res = analyse(doc, a.water, gamma, a.nu, Strength(a.layer_phi, a.layer_c),
                  Strength(a.sr_phi, a.sr_c), Strength(a.bf_phi, a.bf_c), not a.no_ramps,
                  a.factor_sr, a.critical, a.capacity)
    res["unit_weight"] = gamma
    report(res, a.cross_section)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1, default=str)


if __name__ == "__main__":
    sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))
    main()
