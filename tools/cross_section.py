#!/usr/bin/python3
"""Cross-sections of the landslide scenes (GeoJSON, docs/input.md "Cross-section files").

    tools/cross_section.py monocline OUT.geojson [--length 1500] [--dip 21] [--layers 5]
                           [--thickness 10] [--buttress 30] [--runout 1000]
                           [--runout-dip 5] [--headroom 50] [--scale 1] [--name NAME]
    tools/cross_section.py plot IN.geojson [OUT.png]

`monocline` writes the thesis's chapter-5 geometry built from the numbers of its §5.3.1 (the
figure itself is not in the text): a monocline of `layers` layers, each `thickness` m thick
across the bedding, dipping `dip` degrees over `length` m along the slope, resting on the
rupture surface SR (the bedding plane under the lowest layer); at the toe the layers end
against the frontal buttress BF, a line rising at `buttress` degrees from SR's lower end to
the top of the pile; beyond BF's top the separation surface SS descends at `runout-dip`
degrees over `runout` m (where the mass runs out); the head of the slope and the end of SS are
vertical boundary walls; the box is closed by a flat lid `headroom` m above the highest point
of the free surface. Choices of this script, not of the thesis: the buttress angle, the
run-out surface, the headroom, and the layers' thickness: the text gives both a monocline of
"≃ 50 m" and "5 couches d'environ 13.5 m" (67.5 m); its ≃ 20 000 disks of d in [1, 4] m (mean
disk area pi m², packing about 0.83) fill 1.5 km x 50 m, not 67.5 m (27 000 disks), so the
default is five layers of 10 m. `--scale` multiplies every length (the reduced scene:
--scale 0.316 for about a tenth of the area). Units: metres, x along the section, y up.

`plot` draws a cross-section (the box, the layers coloured, the lines with their roles and
names) to OUT.png (default: IN with .png), so that a drawing can be checked by eye.
"""
import argparse
import json
import math
import os
import sys


def monocline(length, dip, layers, thickness, buttress, runout, runout_dip, headroom, scale,
              name):
    a, b = math.radians(dip), math.radians(buttress)
    horizontal = length * math.cos(a) * scale
    tv = thickness / math.cos(a) * scale        # a layer's vertical thickness
    head = horizontal * math.tan(a)              # SR's height at the head (x = 0)

    def bedding(k, x):                           # top of layer k - 1 (k = 0: SR)
        return head - x * math.tan(a) + k * tv

    def on_buttress(k):                          # where bedding k meets BF
        x = horizontal + k * tv / (math.tan(a) + math.tan(b))
        return (x, (x - horizontal) * math.tan(b))

    toe = (horizontal, 0.0)
    top_front = on_buttress(layers)
    end = (top_front[0] + runout * math.cos(math.radians(runout_dip)) * scale,
           top_front[1] - runout * math.sin(math.radians(runout_dip)) * scale)
    y_lid = bedding(layers, 0.0) + headroom * scale
    r = lambda p: [round(p[0], 6), round(p[1], 6)]  # noqa: E731

    def feature(fname, role, kind, coords, **props):
        return {"type": "Feature", "properties": {"name": fname, "role": role, **props},
                "geometry": {"type": kind, "coordinates": coords}}

    box = [(0.0, head), toe, top_front, end, (end[0], y_lid), (0.0, y_lid), (0.0, head)]
    feats = [feature("box", "box", "Polygon", [[r(p) for p in box]])]
    for k in range(layers):
        ring = [(0.0, bedding(k, 0.0)), on_buttress(k), on_buttress(k + 1),
                (0.0, bedding(k + 1, 0.0))]
        if k == 0:
            ring[1] = toe
        ring.append(ring[0])
        feats.append(feature(f"L{k + 1}", "layer", "Polygon", [[r(p) for p in ring]],
                             description=f"layer {k + 1} of {layers} from the bottom"))
    feats += [
        feature("SR", "rupture_surface", "LineString", [r((0.0, head)), r(toe)],
                description="rupture surface: the bedding plane under the lowest layer"),
        feature("BF", "frontal_buttress", "LineString", [r(toe), r(top_front)],
                description=f"frontal buttress, rising at {buttress} degrees"),
        feature("SS", "separation_surface", "LineString", [r(top_front), r(end)],
                description=f"separation surface, descending at {runout_dip} degrees"),
        feature("head", "boundary", "LineString", [r((0.0, head)), r((0.0, y_lid))]),
        feature("end", "boundary", "LineString", [r(end), r((end[0], y_lid))]),
        feature("surface", "free_surface", "LineString",
                [r((0.0, bedding(layers, 0.0))), r(top_front)]),
    ]
    for k in range(1, layers):
        feats.append(feature(f"I{k}", "interface", "LineString",
                             [r((0.0, bedding(k, 0.0))), r(on_buttress(k))]))
    return {"type": "FeatureCollection", "name": name, "units": "m",
            "description": (f"monocline: {layers} layers of {thickness * scale:g} m dipping "
                            f"{dip:g} degrees over {length * scale:g} m along the slope "
                            f"(tools/cross_section.py monocline)"),
            "features": feats}


ROLE_STYLE = {"rupture_surface": ("tab:red", 2.5), "frontal_buttress": ("tab:purple", 2.5),
              "separation_surface": ("tab:green", 2.5), "boundary": ("black", 1.5),
              "free_surface": ("tab:blue", 1.0), "interface": ("grey", 0.6)}


def plot(path, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon
    with open(path) as f:
        doc = json.load(f)
    fig, ax = plt.subplots(figsize=(12, 4.5))
    cmap = plt.get_cmap("tab10")
    n_layer = 0
    for feat in doc["features"]:
        props, geom = feat["properties"], feat["geometry"]
        if props["role"] == "box":
            ring = geom["coordinates"][0]
            ax.add_patch(Polygon([p[:2] for p in ring], closed=True, fill=False, ls="--",
                                 lw=0.8, ec="0.4", label="box"))
        elif props["role"] == "layer":
            ring = geom["coordinates"][0]
            ax.add_patch(Polygon([p[:2] for p in ring], closed=True, alpha=0.45,
                                 fc=cmap(n_layer % 10), ec="none", label=props["name"]))
            n_layer += 1
    for feat in doc["features"]:
        props, geom = feat["properties"], feat["geometry"]
        if geom["type"] != "LineString":
            continue
        color, lw = ROLE_STYLE.get(props["role"], ("black", 1))
        xs = [p[0] for p in geom["coordinates"]]
        ys = [p[1] for p in geom["coordinates"]]
        ax.plot(xs, ys, color=color, lw=lw,
                label=f"{props['name']} ({props['role']})" if props["role"] != "interface"
                else None)
        if props["role"] in ("rupture_surface", "frontal_buttress", "separation_surface"):
            k = len(xs) // 2
            ax.annotate(props["name"], ((xs[k - 1] + xs[k]) / 2, (ys[k - 1] + ys[k]) / 2),
                        color=color, fontsize=11, weight="bold", xytext=(0, -14),
                        textcoords="offset points")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x along the section (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(doc.get("name", os.path.basename(path)))
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    print(f"cross_section: wrote {out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("monocline")
    m.add_argument("out")
    m.add_argument("--length", type=float, default=1500.0)
    m.add_argument("--dip", type=float, default=21.0)
    m.add_argument("--layers", type=int, default=5)
    m.add_argument("--thickness", type=float, default=10.0)
    m.add_argument("--buttress", type=float, default=30.0)
    m.add_argument("--runout", type=float, default=1000.0)
    m.add_argument("--runout-dip", type=float, default=5.0)
    m.add_argument("--headroom", type=float, default=50.0)
    m.add_argument("--scale", type=float, default=1.0)
    m.add_argument("--name", default="Jiufengershan-like monocline (thesis chapter 5)")
    p = sub.add_parser("plot")
    p.add_argument("path")
    p.add_argument("out", nargs="?")
    a = ap.parse_args()
    if a.cmd == "monocline":
        if not (0 < a.dip < 90 and 0 < a.buttress < 90 and a.layers >= 1 and a.thickness > 0
                and a.length > 0 and a.scale > 0 and a.runout >= 0 and a.headroom > 0):
            sys.exit("cross_section: dip and buttress in (0, 90), layers >= 1, thickness, "
                     "length, scale, headroom > 0, runout >= 0")
        doc = monocline(a.length, a.dip, a.layers, a.thickness, a.buttress, a.runout,
                        a.runout_dip, a.headroom, a.scale, a.name)
        tmp = a.out + ".tmp"
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")
        os.replace(tmp, a.out)
        print(f"cross_section: wrote {a.out} ({len(doc['features'])} features)")
    else:
        plot(a.path, a.out or os.path.splitext(a.path)[0] + ".png")


if __name__ == "__main__":
    main()
