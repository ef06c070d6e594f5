"""How far each controller gets through a channel bend, and whether the sensors steer it:

    python studies/sensors/probe_bend.py [--radius 1.4] [--duration 60] [--seeds 0 1]
                                    [--turn 0.3 0.6 0.9] [--workers 2] [--set KEY=VALUE ...]

Runs the suite's ``bend`` scenario (its channel, its field noise; ``--radius`` changes the
arc's radius) with: the open loop; feedback with the default gains, readings ``local``
around the body (contact with a wall on one side inhibits that side); feedback with
readings ``mirror`` (each cell given the mean of its own and its mirror image's across
the body's vertical midplane, so that the sensors cannot steer, only the walls do); and
feedback with each steering command of ``--turn`` (``descending.turn``, left, for the
whole run). Printed per run: the time the tail ring left the arc (the suite's rule for
a bend, ``-`` if never), how far into the arc it got (degrees about the arc's
centre, past 90 beyond its end), the largest roll, and the speed along the path.
"""

import argparse
import math
import os
import shutil
import tempfile

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", type=float, default=1.4, help="the arc's radius, m (the suite's: 1.4)")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--turn", type=float, nargs="*", default=[0.3, 0.6, 0.9])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="for every run")
    a = ap.parse_args()

    from wormfield import config
    from wormfield.experiments import bench
    from wormfield.experiments.workers import job_key, run_jobs
    from wormfield.mechanics.terrain import bend_point

    length = config.load(None).body.length
    sc = bench.load_scenarios("terrain")["bend"]
    at_x = sc["config"]["terrain"]["at_x"]
    sc["config"]["terrain"]["radius"] = a.radius
    end = bend_point(a.radius, at_x, sc["config"]["terrain"]["angle_deg"])
    rule = bench.rule_of(sc)  # the tail ring out of the bend
    variants = {"open loop": ("open_loop", []), "feedback": ("feedback", []),
                "feedback, mirror": ("feedback", ['sensors.around="mirror"'])}
    for turn in a.turn:
        variants[f"feedback, turn {turn:g}"] = ("feedback", [f"descending.turn={turn}"])
    scratch = tempfile.mkdtemp(prefix="probe_bend_")
    jobs = []
    for name, (ctrl, extra) in variants.items():
        for seed in a.seeds:
            job = dict(scenario="bend", controller=ctrl, seed=seed, duration=a.duration, arch="cpu",
                       precision="f32", rule=rule, variant=name,
                       overrides=bench.seed_sets(seed) + a.set + bench.overrides_of(sc, ctrl) + extra + [bench.NOISE],
                       mcap=os.path.join(scratch, f"{len(jobs)}.mcap"))
            job["key"] = job_key(job)
            jobs.append(job)
    rows = {}
    run_jobs(jobs, workers=a.workers, batch=8, on_result=lambda job, res: rows.__setitem__(job["key"], res))
    shutil.rmtree(scratch, ignore_errors=True)

    print(f"bend of radius {a.radius} m from x = {at_x} m, its end at ({end[0]:.2f}, {end[1]:.2f}); "
          f"{a.duration:g} s, f32; {' '.join(a.set)}")
    print(f"{'variant':22s} seed  tail out (s)    into the arc (deg)  largest roll (deg)  path speed (BL/min)")
    for job in jobs:
        r = rows[job["key"]]
        xy = np.asarray(r["trajectory"])
        into = math.degrees(math.atan2(xy[-1, 0] - at_x, a.radius - xy[-1, 1]))
        path = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
        t = r["time_to_pass_s"]
        print(f"{job['variant']:22s} {job['seed']:4d}  {'-' if math.isnan(t) else f'{t:.1f}':>14s}  {into:18.1f}  "
              f"{r['largest_roll_deg']:18.1f}  {path / length / a.duration * 60:19.2f}" + (f"  {r['error']}" if r["error"] else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
