#!/usr/bin/python3
"""Writes the parameter table of the thesis's chapter 4 simple shear study (168 runs).

    /usr/bin/python3 jobs/shear_study/make_table.py [-o TABLE.csv]

Default output: jobs/shear_study/table.csv (the checked-in table is this script's output;
"-o -" writes to stdout). Standard library only.

Columns: task,friction,rolling_friction,run_dir
  friction          mu_s  -> --set laws.0.friction
  rolling_friction  mu_r  -> --set laws.0.rolling_friction
  run_dir           runs/mu<mu_s>_mur<mu_r>, relative to the study folder
Values are written in TOML number syntax (e.g. 0, 0.05), as task.sh passes them to --set.

Order (nested loops, mu_r fastest):
  task = i_mu_s * 12 + i_mu_r
so the 12 rolling frictions of one mu_s (one line of mu* against mu_r) are 12 consecutive
tasks, i_mu_s = task // 12 (0..13), i_mu_r = task % 12 (0..11).
"""
import argparse
import csv
import os
import sys

# The thesis's value sets, as TOML numbers (strings, so the table and the run folders say
# exactly what is passed to talus).
FRICTION = ["0", "0.01", "0.05", "0.1", "0.15", "0.2", "0.25", "0.3", "0.35", "0.4", "0.5",
            "0.6", "0.7", "0.8"]                                                   # mu_s, 14
ROLLING_FRICTION = ["0", "0.01", "0.05", "0.1", "0.15", "0.2", "0.25", "0.3", "0.35", "0.4",
                    "0.5", "0.6"]                                                  # mu_r, 12
COLUMNS = ["task", "friction", "rolling_friction", "run_dir"]

HERE = os.path.dirname(os.path.abspath(__file__))


def rows():
    task = 0
    for mu in FRICTION:
        for mur in ROLLING_FRICTION:
            yield [str(task), mu, mur, "runs/mu%s_mur%s" % (mu, mur)]
            task += 1


def write(f, table):
    w = csv.writer(f, lineterminator="\n")
    w.writerow(COLUMNS)
    w.writerows(table)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "table.csv"),
                    help="CSV file to write ('-' for stdout; default: %(default)s)")
    args = ap.parse_args(argv)
    table = list(rows())
    assert len(table) == len(FRICTION) * len(ROLLING_FRICTION)
    assert len({r[3] for r in table}) == len(table), "run_dir not unique"
    if args.output == "-":
        write(sys.stdout, table)
        return 0
    with open(args.output, "w", newline="") as f:
        write(f, table)
    print("make_table: wrote %d rows to %s" % (len(table), args.output), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
