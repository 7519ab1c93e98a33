#!/usr/bin/python3
"""Plots paired_start.json (this folder): Z from 5 ms mean forces and from one step's impulses
against time, at three time steps, on one 300-disk sample. Writes paired_start.png."""
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
data = json.load(open(os.path.join(HERE, "paired_start.json")))
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
for dt, color in zip(("5e-4", "1e-4", "5e-5"), ("tab:blue", "tab:orange", "tab:green")):
    d = data[dt]
    a.plot(d["time_s"], d["z_window"], "o-", color=color, ms=3, label=f"dt {dt} s")
    b.plot(d["time_s"], d["z_step"], "o-", color=color, ms=3, label=f"dt {dt} s")
a.set_title("Z of the 5 ms mean forces (talus analyse)", fontsize=10)
b.set_title("Z of one step's impulses", fontsize=10)
for ax in (a, b):
    ax.set_xlabel("time since the start of shear (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
a.set_ylabel("coordination Z")
fig.suptitle("same 300-disk sample, sheared at three time steps (paired start)", fontsize=10)
fig.tight_layout()
fig.savefig(os.path.join(HERE, "paired_start.png"), dpi=90)
