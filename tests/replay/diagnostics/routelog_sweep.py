#!/usr/bin/env python3
"""Generalization sweep of the along-track localizer on route logs it was not tuned on.

Generates route logs from the Kok & Solin square.csv with make_routelogs.py (every lap as the
teach lap, the other three as repeats, several odometry scale errors and noise seeds), replays
each set with `magnav replay --json`, and prints per scale error the mean and worst magnetic
p90 and how many runs meet the issue-6 targets (median <= 0.15 m, p90 <= 0.30 m, odometry
alone >= 3x worse at p90).

  python3 tests/replay/diagnostics/routelog_sweep.py --magnav build/magnav \
      --source ../shared/data/kok_solin_1d_magslam/square.csv [--config FILE] [--seeds 1,2,3]
"""
import argparse, json, os, statistics as st, subprocess, sys, tempfile

here = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("--magnav", required=True)
ap.add_argument("--source", required=True)
ap.add_argument("--laps", default="0,206,393,568,744")
ap.add_argument("--scales", default="0.95,1.05,1.10")
ap.add_argument("--seeds", default="1,2,3")
ap.add_argument("--config", default=None, help="nav options for magnav replay")
a = ap.parse_args()
nlaps = len(a.laps.split(",")) - 1
runs = []
with tempfile.TemporaryDirectory() as tmp:
    for teach in range(1, nlaps + 1):
        for scale in (float(s) for s in a.scales.split(",")):
            for seed in (int(s) for s in a.seeds.split(",")):
                d = os.path.join(tmp, "t%d_s%.3f_n%d" % (teach, scale, seed))
                subprocess.run([sys.executable, os.path.join(here, "make_routelogs.py"), "--source", a.source,
                                "--laps", a.laps, "--teach-lap", str(teach), "--scale", str(scale),
                                "--noise", "0.02", "--seed", str(seed), "--out", d], check=True)
                laps = [j for j in range(1, nlaps + 1) if j != teach]
                cmd = [a.magnav, "replay", "--teach", os.path.join(d, "teach.csv"), "--json", os.path.join(d, "out.json")]
                for j in laps:
                    cmd += ["--repeat", os.path.join(d, "repeat_lap%d.csv" % j)]
                if a.config:
                    cmd += ["--config", a.config]
                p = subprocess.run(cmd, capture_output=True, text=True)
                if p.returncode != 0:
                    sys.exit("magnav replay failed (%d): %s" % (p.returncode, (p.stdout + p.stderr)[-500:]))
                out = json.load(open(os.path.join(d, "out.json")))
                for j, r in zip(laps, out["repeats"]):
                    m, o = r["along_track_error"]["magnetic"], r["along_track_error"]["odometry_only"]
                    runs.append(dict(teach=teach, repeat=j, scale=scale, seed=seed, med=m["median_m"],
                                     p90=m["p90_m"], odo_p90=o["p90_m"]))


def line(label, g):
    ok = [r["med"] <= 0.15 and r["p90"] <= 0.30 and r["odo_p90"] >= 3 * r["p90"] for r in g]
    print("%-10s p90 mean %.3f worst %.3f | median mean %.3f | median<=0.15 %3d  p90<=0.30 %3d  all three %3d  of %d"
          % (label, st.mean(r["p90"] for r in g), max(r["p90"] for r in g), st.mean(r["med"] for r in g),
             sum(r["med"] <= 0.15 for r in g), sum(r["p90"] <= 0.30 for r in g), sum(ok), len(g)))


for scale in sorted(set(r["scale"] for r in runs)):
    line("scale %.2f" % scale, [r for r in runs if r["scale"] == scale])
line("all", runs)
worst = max(runs, key=lambda r: r["p90"])
print("worst run: teach lap %d, repeat lap %d, scale %.2f, seed %d: median %.3f p90 %.3f m" %
      (worst["teach"], worst["repeat"], worst["scale"], worst["seed"], worst["med"], worst["p90"]))
