#!/usr/bin/env python3
"""What the compass's wander alone costs in the suite's landmark-less stretches.

A bound, not a simulation of the robot: for every course of the suite (manifest.json), a robot
enters each landmark-less stretch (contiguous ones merged) exactly on the path, having learned the
compass bias over the WINDOW metres before the entry (the day's bias plus the mean of the two
days' wander over that window, plus BIAS_NOISE), and then steers exactly by the map's azimuth
less the applied bias (learned x exp(-travel since learned / FADE); FADE 0 holds it). Its heading
error is the difference of the two days' wander (each a Gauss-Markov process of the course's
sigma and 120 s at 0.6 m/s, as the generator writes it into the scenario) plus the day bias less
the applied one; it has left the path when the integral of its sine exceeds LIMIT. No controller
lag, no other compass error (the simulator adds the robot's currents, warming and steel), no
LIDAR: every real run is at least this exposed, so 1 - P(left) is an upper bound on what any
method that steers by the compass through these stretches can complete.

usage: compass_ceiling.py [--suite DIR] [--fade M] [--runs N] [--limit M] [--seed S]
"""
import argparse
import json
import math
import os
import random

SPEED_MPS = 0.6
WANDER_TIME_CONSTANT_S = 120.0
STEP_M = 0.5
WINDOW_M = 20.0
BIAS_NOISE_DEG = 0.1


def wander(rng, sigma_rad, n):
    a = math.exp(-STEP_M / (WANDER_TIME_CONSTANT_S * SPEED_MPS))
    q = sigma_rad * math.sqrt(1.0 - a * a)
    w, out = rng.gauss(0.0, sigma_rad), []
    for _ in range(n):
        out.append(w)
        w = a * w + rng.gauss(0.0, q)
    return out


def merged(stretches):
    out = []
    for a, b in stretches:
        if out and a - out[-1][1] < 5.0:
            out[-1][1] = b
        else:
            out.append([a, b])
    return out


def completes(rng, sigma, bias, stretches, fade_m, limit_m):
    for s0, s1 in stretches:
        nl, n = int(WINDOW_M / STEP_M), int((s1 - s0) / STEP_M)
        wr, wt = wander(rng, sigma, nl + n), wander(rng, sigma, nl + n)
        diff = [r - t for r, t in zip(wr, wt)]
        learned = bias + sum(diff[:nl]) / nl + rng.gauss(0.0, math.radians(BIAS_NOISE_DEG))
        y, since = rng.gauss(0.0, 0.05), WINDOW_M / 2
        for i in range(n):
            applied = learned * (math.exp(-(since + i * STEP_M) / fade_m) if fade_m > 0 else 1.0)
            y += math.sin(diff[nl + i] + bias - applied) * STEP_M
            if abs(y) > limit_m:
                return False
    return True


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default=os.path.join(here, "suite"))
    ap.add_argument("--fade", type=float, default=100.0, help="fade length [m]; 0 holds the bias")
    ap.add_argument("--runs", type=int, default=1000, help="Monte Carlo runs per course")
    ap.add_argument("--limit", type=float, default=2.0, help="left the path beyond this [m]")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    manifest = json.load(open(os.path.join(args.suite, "manifest.json")))
    for part in ("tuning", "holdout"):
        total = 0.0
        for c in manifest[part]:
            scenario = json.load(open(os.path.join(args.suite, part, c["name"] + ".json")))
            sigma = math.radians(scenario["sensors"]["magnetometer"]["heading_drift_sigma_degrees"])
            bias = math.radians(abs(c["compass_bias_degrees"]))
            stretches = merged(c["landmark_less_m"])
            ok = sum(completes(rng, sigma, bias, stretches, args.fade, args.limit)
                     for _ in range(args.runs)) / args.runs
            total += ok
            print("%-8s %s  open %-22s wander %.2f deg  bias %.2f deg  completes %.2f" %
                  (part, c["name"], " ".join("%d-%d" % tuple(s) for s in stretches),
                   math.degrees(sigma), math.degrees(bias), ok))
        print("%-8s at most %.1f %% of runs complete (fade %g m, limit %.1f m, %d runs per course)" %
              (part, 100.0 * total / len(manifest[part]), args.fade, args.limit, args.runs))


if __name__ == "__main__":
    main()
