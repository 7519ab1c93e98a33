#!/usr/bin/python3
"""Tabulates and plots the critical state of the simple shear study's completed runs.

    /usr/bin/python3 jobs/shear_study/collect_plot.py [--table TABLE] [--dir STUDY_DIR]
        [--summary-name NAME] [-o OUTDIR] [--mu-s-lines 0,0.1,0.2,0.4,0.8]

Called by jobs/shear_study/collect.sh; can be run by hand. For every row of the table
(default jobs/shear_study/table.csv: task,friction,rolling_friction,run_dir) it reads
STUDY_DIR/<run_dir>/NAME (default shear.summary.json) and keeps the runs whose summary says
"completed": true. It writes, in OUTDIR (default STUDY_DIR):

  critical_state.csv  one row per completed run, in task order, with the columns
                        mu_s, mu_r                    the table's values (as passed to talus)
                        mu_wall, mu_wall_error        critical_state.mu_wall, _error
                        mu_star, mu_star_error        critical_state.mu_star, _error
                        nu, nu_error                  critical_state.packing_fraction, _error
                        I                             critical_state.inertial_number
                      (means over the critical window +- standard errors, as talus writes them;
                      a value talus wrote as null, i.e. not finite, is an empty cell)
  mu_star_map.png     (a) mu* against mu_s, one line per mu_r, with error bars;
                      (b) mu* against mu_r for a few mu_s (--mu-s-lines; the values without
                      data are left out)

A completed run whose summary cannot be read, has no "critical_state", or whose "parameters"
(friction, rolling_friction) differ from its table row is reported on stderr and left out.
Standard library and matplotlib (Agg backend) only.
Exit status: 0 done; 1 no completed run (nothing written) or some completed runs left out;
2 bad input (table or study folder missing, bad table header, bad option).
"""
import argparse
import csv
import math
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import talus_h5  # noqa: E402
TABLE_COLUMNS = ["task", "friction", "rolling_friction", "run_dir"]
CSV_COLUMNS = ["mu_s", "mu_r", "mu_wall", "mu_wall_error", "mu_star", "mu_star_error", "nu",
               "nu_error", "I"]
# CSV column -> key of the summary's "critical_state"
STATE_KEYS = [("mu_wall", "mu_wall"), ("mu_wall_error", "mu_wall_error"),
              ("mu_star", "mu_star"), ("mu_star_error", "mu_star_error"),
              ("nu", "packing_fraction"), ("nu_error", "packing_fraction_error"),
              ("I", "inertial_number")]
DEFAULT_LINES = "0,0.1,0.2,0.4,0.8"
COMPLETED = re.compile(r'"completed"\s*:\s*true')


def warn(msg):
    print("collect_plot: " + msg, file=sys.stderr)


def number(v):
    """A summary value as a float (NaN for null, missing or not a number)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return math.nan
    return float(v)


def cell(x):
    return "" if math.isnan(x) else repr(x)


def read_table(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0] != TABLE_COLUMNS:
        raise ValueError("table %s: header %s, expected %s"
                         % (path, ",".join(rows[0]) if rows else "(empty)",
                            ",".join(TABLE_COLUMNS)))
    out = []
    for r in rows[1:]:
        if not r:
            continue
        if len(r) != 4:
            raise ValueError("table %s: malformed row %s" % (path, ",".join(r)))
        out.append({"task": int(r[0]), "mu_s": r[1], "mu_r": r[2], "run_dir": r[3]})
    return out


def same(a, b):
    return abs(a - b) <= 1e-12 * max(1.0, abs(a), abs(b))


def collect(table, study_dir, summary_name):
    """Returns (records, n_left_out): one record per usable completed run."""
    records, left_out = [], 0
    for row in table:
        path = os.path.join(study_dir, row["run_dir"], summary_name)
        if not os.path.isfile(path):
            continue
        try:
            s = talus_h5.read_summary(path)
        except (OSError, ValueError) as e:
            # collect.sh counts it complete if it says "completed": true (its grep)
            with open(path, errors="replace") as f:
                if COMPLETED.search(f.read()):
                    warn("task %d: %s: cannot read it (%s): left out" % (row["task"], path, e))
                    left_out += 1
            continue
        if not isinstance(s, dict) or s.get("completed") is not True:
            continue
        state = s.get("critical_state")
        if not isinstance(state, dict):
            warn("task %d: %s: no \"critical_state\": left out" % (row["task"], path))
            left_out += 1
            continue
        params = s.get("parameters") if isinstance(s.get("parameters"), dict) else {}
        bad = []
        for key, col in (("friction", "mu_s"), ("rolling_friction", "mu_r")):
            if key in params and not same(number(params[key]), float(row[col])):
                bad.append("%s %s (table: %s)" % (key, params[key], row[col]))
        if bad:
            warn("task %d: %s: parameters differ from the table: %s: left out"
                 % (row["task"], path, "; ".join(bad)))
            left_out += 1
            continue
        rec = {"task": row["task"], "mu_s": row["mu_s"], "mu_r": row["mu_r"]}
        for col, key in STATE_KEYS:
            rec[col] = number(state.get(key))
        records.append(rec)
    return records, left_out


def write_csv(records, path):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(CSV_COLUMNS)
        for r in records:
            w.writerow([r["mu_s"], r["mu_r"]] + [cell(r[c]) for c, _ in STATE_KEYS])
    os.replace(tmp, path)


def series(records, key, value, x):
    """The points of the records with records[key] == value, sorted by x, NaN mu* left out."""
    pts = sorted((float(r[x]), r["mu_star"], r["mu_star_error"]) for r in records
                 if same(float(r[key]), value) and not math.isnan(r["mu_star"]))
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    es = [0.0 if math.isnan(p[2]) else p[2] for p in pts]
    return xs, ys, es


def plot(records, path, lines, n_rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mu_r_values = sorted({float(r["mu_r"]) for r in records})
    mu_s_values = sorted({float(r["mu_s"]) for r in records})
    chosen = [v for v in lines if any(same(v, m) for m in mu_s_values)]
    if not chosen:  # none of the requested values has data: up to 5 of those that have
        step = max(1, math.ceil(len(mu_s_values) / 5))
        chosen = mu_s_values[::step]

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.2))
    cmap = plt.get_cmap("viridis")
    for k, mur in enumerate(mu_r_values):
        xs, ys, es = series(records, "mu_r", mur, "mu_s")
        if not xs:
            continue
        c = cmap(k / max(1, len(mu_r_values) - 1))
        ax1.errorbar(xs, ys, yerr=es, color=c, marker="o", ms=3.5, lw=1.2, capsize=2.5,
                     label=r"$\mu_r$ = %g" % mur)
    ax1.set_xlabel(r"sliding friction $\mu_s$")
    ax1.set_ylabel(r"contact friction coefficient $\mu^*$ (critical state)")
    ax1.set_title(r"(a) $\mu^*$ against $\mu_s$, one line per $\mu_r$")
    ax1.grid(alpha=0.3)
    if ax1.get_legend_handles_labels()[0]:
        ax1.legend(fontsize=7.5, ncol=2, loc="best")

    cmap2 = plt.get_cmap("plasma")
    for k, mus in enumerate(chosen):
        xs, ys, es = series(records, "mu_s", mus, "mu_r")
        if not xs:
            continue
        c = cmap2(0.85 * k / max(1, len(chosen) - 1))
        ax2.errorbar(xs, ys, yerr=es, color=c, marker="s", ms=3.5, lw=1.2, capsize=2.5,
                     label=r"$\mu_s$ = %g" % mus)
    ax2.set_xlabel(r"rolling friction $\mu_r$")
    ax2.set_ylabel(r"$\mu^*$ (critical state)")
    ax2.set_title(r"(b) $\mu^*$ against $\mu_r$ for a few $\mu_s$")
    ax2.grid(alpha=0.3)
    if ax2.get_legend_handles_labels()[0]:
        ax2.legend(fontsize=8, loc="best")

    fig.suptitle("simple shear study: critical state of %d of %d runs (mean ± standard error)"
                 % (len(records), n_rows))
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--table", default=os.path.join(ROOT, "jobs", "shear_study", "table.csv"),
                    help="the parameter table (default: %(default)s)")
    ap.add_argument("--dir", default="out/shear_study",
                    help="the study folder holding the run folders (default: %(default)s)")
    ap.add_argument("--summary-name", default="shear.summary.json",
                    help="file name of a run's summary (default: %(default)s)")
    ap.add_argument("-o", "--output-dir", default=None,
                    help="where to write critical_state.csv and mu_star_map.png "
                         "(default: the study folder)")
    ap.add_argument("--mu-s-lines", default=DEFAULT_LINES,
                    help="the mu_s of panel (b), comma-separated (default: %(default)s)")
    args = ap.parse_args(argv)
    try:
        lines = [float(v) for v in args.mu_s_lines.split(",") if v.strip()]
    except ValueError:
        warn("error: --mu-s-lines '%s' is not a comma-separated list of numbers"
             % args.mu_s_lines)
        return 2
    try:
        table = read_table(args.table)
    except (OSError, ValueError) as e:
        warn("error: %s" % e)
        return 2
    if not os.path.isdir(args.dir):
        warn("error: study folder %s not found" % args.dir)
        return 2
    out_dir = args.output_dir or args.dir
    os.makedirs(out_dir, exist_ok=True)

    records, left_out = collect(table, args.dir, args.summary_name)
    if not records:
        warn("no usable completed run in %s (%d rows): nothing written" % (args.dir, len(table)))
        return 1
    csv_path = os.path.join(out_dir, "critical_state.csv")
    png_path = os.path.join(out_dir, "mu_star_map.png")
    write_csv(records, csv_path)
    plot(records, png_path, lines, len(table))
    warn("%d completed run(s) of %d%s: wrote %s and %s"
         % (len(records), len(table),
            ", %d left out (see above)" % left_out if left_out else "", csv_path, png_path))
    return 1 if left_out else 0


if __name__ == "__main__":
    sys.exit(main())
