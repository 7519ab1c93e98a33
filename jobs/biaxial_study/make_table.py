#!/usr/bin/python3
"""Writes the parameter table of the thesis's chapter 3 biaxial study (630 runs).

    /usr/bin/python3 jobs/biaxial_study/make_table.py [-o TABLE.csv]

Default output: jobs/biaxial_study/table.csv (the checked-in table is this script's output;
"-o -" writes to stdout). Standard library only.

Columns: task,friction,rolling_friction,bond_strength,pressure,run_dir
  friction          mu_s      -> --set laws.0.friction
  rolling_friction  mu_r      -> --set laws.0.rolling_friction
  bond_strength     sigma_a   -> --set laws.0.bond_strength  (N/m per m)
  pressure          p         -> --set biaxial.pressure      (N/m)
  run_dir           runs/mu<mu_s>_mur<mu_r>_sa<sigma_a>_p<p>, relative to the study folder
Values are written in TOML number syntax (e.g. 0.25, 4e6), as task.sh passes them to --set.

Order (nested loops, the last one fastest):
  task = ((i_mu_s * 3 + i_mu_r) * 6 + i_sigma_a) * 5 + i_p
so the 5 pressures of one Mohr-Coulomb group (mu_s, mu_r, sigma_a) are 5 consecutive tasks,
group number task // 5 (0..125).
"""
import argparse
import csv
import os
import sys

# The thesis's value sets, as TOML numbers (strings, so the table and the run folders say
# exactly what is passed to talus).
FRICTION = ["0.01", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6"]          # mu_s
ROLLING_FRICTION = ["0", "0.1", "0.25"]                                 # mu_r
BOND_STRENGTH = ["0", "1e6", "2e6", "4e6", "10e6", "20e6"]              # sigma_a, N/m
PRESSURE = ["1e6", "2e6", "4e6", "8e6", "16e6"]                         # p, N/m
COLUMNS = ["task", "friction", "rolling_friction", "bond_strength", "pressure", "run_dir"]

HERE = os.path.dirname(os.path.abspath(__file__))


def rows():
    task = 0
    for mu in FRICTION:
        for mur in ROLLING_FRICTION:
            for sa in BOND_STRENGTH:
                for p in PRESSURE:
                    run_dir = "runs/mu%s_mur%s_sa%s_p%s" % (mu, mur, sa, p)
                    yield [str(task), mu, mur, sa, p, run_dir]
                    task += 1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "table.csv"),
                    help="CSV file to write ('-' for stdout; default: %(default)s)")
    args = ap.parse_args(argv)
    table = list(rows())
    assert len({r[5] for r in table}) == len(table), "run_dir not unique"
    if args.output == "-":
        w = csv.writer(sys.stdout, lineterminator="\n")
        w.writerow(COLUMNS)
        w.writerows(table)
        return 0
    with open(args.output, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        w.writerows(table)
    print("make_table: wrote %d rows to %s" % (len(table), args.output), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
