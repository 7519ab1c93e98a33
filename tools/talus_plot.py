"""What the run plotters share (plot_biaxial.py, plot_shear.py): a run's summary next to its
file, its observables at a common step list, the summary's parameters as legend labels.

A plotter keeps its own table PARAMETERS {summary key: (symbol, scale, unit)} and its default
label keys, and passes them in.
"""
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402


def read_run_summary(h5_path, prog):
    """The summary dict of the run file h5_path, or None (no file; unreadable or not a JSON
    object: warned on stderr as '<prog>: warning: ...')."""
    path = talus_h5.summary_path(h5_path)
    if not os.path.isfile(path):
        return None
    try:
        data = talus_h5.read_summary(path)
    except (OSError, ValueError) as e:
        print("%s: warning: ignoring %s: %s" % (prog, path, e), file=sys.stderr)
        return None
    if not isinstance(data, dict):
        print("%s: warning: ignoring %s: not a JSON object" % (prog, path), file=sys.stderr)
        return None
    return data


def at_steps(group, name, steps):
    """group/<name>/value (an observable's series) at the rows whose step is in `steps`, NaN
    where it has none. ValueError when the series is not one-dimensional."""
    g = group[name]
    value = g["value"][...].astype(float)
    if value.ndim != 1:
        raise ValueError("value is not one-dimensional")
    own = g["step"][...] if "step" in g else steps
    if own.shape == steps.shape and np.array_equal(own, steps):
        return value
    # Rows written at other steps (should not happen: all observables share one step list).
    idx = np.searchsorted(own, steps)
    ok = (idx < len(own)) & (own[np.minimum(idx, len(own) - 1)] == steps)
    out = np.full(steps.shape, np.nan)
    out[ok] = value[idx[ok]]
    return out


def number(d, key):
    """d[key] as a finite float, or None."""
    if not isinstance(d, dict):
        return None
    v = d.get(key)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return None


def parameters(run):
    """The 'parameters' dict of run['summary'], or None."""
    s = run["summary"]
    p = s.get("parameters") if isinstance(s, dict) else None
    return p if isinstance(p, dict) else None


def format_parameter(table, key, value):
    """'symbol = value unit' with the plotter's table (key itself when it is not in it)."""
    symbol, scale, unit = table.get(key, (key, 1.0, ""))
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        text = "%g" % (value * scale)
    else:
        text = str(value)
    return "%s = %s%s" % (symbol, text, " " + unit if unit else "")


def label_keys(runs, requested, table, defaults):
    """Parameter keys for the legend labels (--label KEY[,KEY...]; by default `defaults` plus
    every key of the table whose value differs between the runs), or None for the file stems
    (--label stem)."""
    if requested == "stem":
        return None
    if requested:
        return [k.strip() for k in requested.split(",") if k.strip()]
    keys = list(defaults)
    params = [p for p in map(parameters, runs) if p is not None]
    for k in table:
        if k not in keys and len({json.dumps(p.get(k)) for p in params}) > 1:
            keys.append(k)
    return keys


def run_labels(runs, keys, table):
    """A legend label per run from its parameters (its file stem without a summary, or when
    keys is None); labels that would be equal get their stem added."""
    labels = []
    for run in runs:
        p = parameters(run)
        parts = [format_parameter(table, k, p[k]) for k in keys if k in p] if (
            keys is not None and p is not None) else []
        labels.append(", ".join(parts) if parts else run["stem"])
    for i, label in enumerate(labels):  # make duplicates distinct
        if labels.count(label) > 1 and label != runs[i]["stem"]:
            labels[i] = "%s (%s)" % (label, runs[i]["stem"])
    return labels
