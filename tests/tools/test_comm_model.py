#!/usr/bin/python3
"""Tests of the MPI traffic counter (tools/mpi_traffic.c) and the communication model
(tools/comm_model.py, issue 19).

    /usr/bin/python3 tests/tools/test_comm_model.py --talus build/release/talus \
        --lib build/release/libtalus_mpi_traffic.so [-v]

The counter, preloaded into a 2-rank run of a tiny periodic shear: every rank writes its
file; the run reduces and exchanges (collectives, sends to the other rank and to no other);
twice the steps make more calls; with TALUS_MPI_TRAFFIC_SITES the collectives are listed by
call site, in the talus executable, adding up to the collective calls. The model: the split of
two solves into a part per step and a part per sweep recovers known parts; the projection of
a synthetic measurement equals its formula by hand and falls with the rank count.
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))
sys.path.insert(0, HERE)
import comm_model as cm  # noqa: E402
import tiny_scenes  # noqa: E402

TALUS = os.path.join(REPO, "build", "release", "talus")
LIB = os.path.join(REPO, "build", "release", "libtalus_mpi_traffic.so")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
# A sanitizer build of talus (tools/check.sh --asan) accepts the preloaded counter in front
# of its runtime.
ENV["ASAN_OPTIONS"] = ":".join(x for x in (ENV.get("ASAN_OPTIONS"), "verify_asan_link_order=0")
                               if x)


def load(path):
    with open(path) as f:
        return json.load(f)


def save(value, path):
    with open(path, "w") as f:
        json.dump(value, f)


class Counter(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        d = cls.tmp.name
        cls.scene = os.path.join(d, "tiny_shear.toml")
        with open(cls.scene, "w") as f:
            f.write(tiny_scenes.SHEAR % {"dir": d})
        subprocess.run([TALUS, "prepare", cls.scene, "-q"], check=True, cwd=d, env=ENV)
        cls.files = {}
        for steps, sites in ((20, False), (40, False), (40, True)):
            tag = f"s{steps}{'_sites' if sites else ''}"
            env = dict(ENV, TALUS_MPI_TRAFFIC=os.path.join(d, tag), LD_PRELOAD=LIB)
            if sites:
                env["TALUS_MPI_TRAFFIC_SITES"] = "1"
            cmd = ["mpiexec", "-x", "TALUS_MPI_TRAFFIC", "-x", "LD_PRELOAD", "-x", "ASAN_OPTIONS"]
            if sites:
                cmd += ["-x", "TALUS_MPI_TRAFFIC_SITES"]
            cmd += ["-n", "2", TALUS, "run", cls.scene, "-q", "-o", os.path.join(d, "out_" + tag),
                    "--set", f"solver.steps={steps}", "--set", "output.frame_every=0"]
            subprocess.run(cmd, check=True, cwd=d, env=env)
            cls.files[tag] = [load(os.path.join(d, f"{tag}.rank{r}.json")) for r in range(2)]

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_every_rank_writes_its_counts(self):
        for r, j in enumerate(self.files["s20"]):
            self.assertEqual(j["rank"], r)
            self.assertEqual(j["size"], 2)
            q = cm.quantities(j)
            self.assertGreater(q["collectives"], 20)  # at least one per step
            self.assertGreater(q["messages"], 0)
            self.assertGreater(q["bytes"], 0)
            self.assertEqual(sorted(q["peers"]), [1 - r])  # sends go to the other rank only

    def test_more_steps_make_more_calls(self):
        for r in range(2):
            a, b = cm.quantities(self.files["s20"][r]), cm.quantities(self.files["s40"][r])
            for k in ("collectives", "messages", "bytes"):
                self.assertGreater(b[k], a[k], k)

    def test_sites_name_the_talus_calls_and_add_up(self):
        j = self.files["s40_sites"][0]
        sites = j["sites"]
        self.assertGreater(len(sites), 3)
        calls = sum(s["calls"] for s in sites)
        self.assertEqual(calls, cm.quantities(j)["collectives"])
        objects = {f[0] for s in sites for f in s["frames"]}
        self.assertIn(os.path.realpath(TALUS), {os.path.realpath(o) for o in objects if o != "?"})
        # without the variable there are no sites, and the counts are the same run's
        self.assertEqual(self.files["s40"][0]["sites"], [])
        self.assertEqual(cm.quantities(self.files["s40"][0])["collectives"], calls)


class Model(unittest.TestCase):
    def test_split_recovers_the_parts_per_step_and_per_sweep(self):
        # counts per step = a + S b for two solves with S = 1.5 and 12, on two ranks
        a = [{"collectives": 6.0, "messages": 10.0, "bytes": 5000.0},
             {"collectives": 6.0, "messages": 14.0, "bytes": 7000.0}]
        b = [{"collectives": 1.0, "messages": 2.0, "bytes": 800.0},
             {"collectives": 1.0, "messages": 4.0, "bytes": 1200.0}]
        solves = [{"sweeps_per_step": S,
                   "ranks": [dict({q: a[r][q] + S * b[r][q] for q in a[r]}, peers=[1 - r])
                             for r in range(2)]} for S in (1.5, 12.0)]
        split = cm.split_solves(solves)
        for r in range(2):
            self.assertEqual(split[r]["peers"], 1)
            for q in a[r]:
                self.assertAlmostEqual(split[r][q]["per_step"], a[r][q])
                self.assertAlmostEqual(split[r][q]["per_sweep"], b[r][q])
        same = [dict(solves[0]), dict(solves[0])]
        with self.assertRaises(ValueError):
            cm.split_solves(same)

    def test_projection_is_the_formula_and_falls_with_the_ranks(self):
        with tempfile.TemporaryDirectory() as d:
            split = [{"collectives": {"per_step": 6.0, "per_sweep": 1.0},
                      "messages": {"per_step": 20.0, "per_sweep": 4.0},
                      "bytes": {"per_step": 24000.0, "per_sweep": 2000.0}, "peers": 2}]
            traffic = {"binary": "/x/talus", "cases": {"shear/4": {
                "scene": "shear", "ranks": 4, "window": [300, 400], "split": split * 4}}}
            tpath = os.path.join(d, "traffic.json")
            save(traffic, tpath)
            rows = []
            for ranks, window, sweeps, t in ((1, "2-20", 40.0, 0.0155), (1, "300-400", 1.0, 0.0019),
                                             (2, "2-20", 40.0, 0.0082), (2, "300-400", 1.0, 0.0011)):
                rows.append({"binary": "/x/talus", "scene": "shear", "ranks": ranks,
                             "window": window, "median": t, "sweeps": sweeps, "contacts": 15000})
            cpath = os.path.join(d, "step.json")
            save(rows, cpath)
            out = os.path.join(d, "model")
            args = type("A", (), dict(traffic=tpath, compute=cpath, binary=None, latency=2e-6,
                                      overhead=3e-7, bandwidth=5e9, peers=8, disks=["1e6"],
                                      out=out))()
            self.assertEqual(cm.project(args), 0)
            rep = load(out + ".json")
            reg = rep["scenes"]["shear"]["regimes"]["300-400"]
            es = reg["rows"]["1000000"]
            # by hand at P = 1024: t_sweep, t_step from the two one-rank windows
            t_sweep = (0.0155 - 0.0019) / 39.0
            t_step = 0.0019 - t_sweep
            n = 1e6 / 1024
            comp = n / 7000 * (t_step + 1.0 * t_sweep)
            coll = (6.0 + 1.0) * 10 * 2e-6
            rounds = (20.0 + 4.0) / 2
            msg = rounds * 2e-6 + rounds * 8 * 3e-7
            byts = (24000.0 + 2000.0) / 2 * 8 * math.sqrt(n / (7000 / 4)) / 5e9
            last = es[-1]
            self.assertEqual(last["P"], 1024)
            self.assertAlmostEqual(last["t_compute"], comp, delta=1e-12)
            self.assertAlmostEqual(last["t_collectives"], coll, delta=1e-12)
            self.assertAlmostEqual(last["t_messages"], msg, delta=1e-12)
            self.assertAlmostEqual(last["t_bytes"], byts, delta=1e-12)
            self.assertAlmostEqual(last["E_comm"], comp / (comp + coll + msg + byts), places=12)
            e = [x["E_comm"] for x in es]
            self.assertTrue(all(b < a for a, b in zip(e, e[1:])), e)
            self.assertTrue(os.path.exists(out + ".md") and os.path.exists(out + ".png"))


if __name__ == "__main__":
    for flag, name in (("--talus", "TALUS"), ("--lib", "LIB")):
        if flag in sys.argv:
            i = sys.argv.index(flag)
            globals()[name] = os.path.abspath(sys.argv[i + 1])
            del sys.argv[i:i + 2]
    unittest.main()
