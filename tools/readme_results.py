"""The README's results section, generated from the committed result files.

    python tools/readme_results.py            # print the section
    python tools/readme_results.py --write    # the suite's tables and figures in its folder
                                              # (wormfield bench --report), then the section
                                              # in README.md

The section lies between the markers ``<!-- results: begin -->`` and ``<!-- results: end
-->``; ``tests/api/test_docs.py`` fails when the README's copy differs from what this
script makes of the files, so a figure in it can only come from a result file.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # the checkout's wormfield, installed or not
BENCH = "studies/suite/goals/results.json"
PERF = "benchmarks/results/perf_cpu_f32.json"
BEGIN, END = "<!-- results: begin -->", "<!-- results: end -->"
CONTROLLERS = ("open_loop", "feedback", "sine")
# the rows the README shows (the goals' rungs, flat ground and a scenario the feedback was
# trained on, its training seeds' row beside); the rest are in the results folder
README_SCENARIOS = ("flat", "step@0.05", "step@0.1", "bend_radius_left@0.28", "bend_radius_right@0.28",
                    "slope_up@25", "bumps@0.02")


def _load(rel: str) -> dict:
    with open(os.path.join(ROOT, rel)) as fh:
        return json.load(fh)


def _num(v, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def bench_section() -> list[str]:
    from wormfield.experiments.bench import ladders, load_scenarios, worker_minutes

    data = _load(BENCH)
    rows = data["table"]
    controllers = [c for c in CONTROLLERS if any(r["controller"] == c for r in rows)]
    flat = {r["controller"]: r["speed_bl_min"] for r in rows if r["scenario"] == "flat" and r["seed_set"] == "held-out"}
    wall = f", {len(data['runs'])} runs in {worker_minutes(data['runs']):.0f} worker-minutes on 2 cores"
    out = [f"The suite on the goals' ladders (f32, commit {data['commit']}, config {data['config_hash']}{wall};",
           f"the command, every run, the full table and `ladders.png` in `{os.path.dirname(BENCH)}/`): success",
           "by the rule (last column), speed along the first heading (BL/min, mean ± spread over seeds),",
           "against flat, the time to pass and the margin at the end (beyond, or short of, the rule).",
           "",
           "| scenario | controller | seeds | success | speed (BL/min) | vs flat | time to pass (s) | margin | rule |",
           "|---|---|---|---|---|---|---|---|---|"]
    for name in (n for n in README_SCENARIOS if any(r["scenario"] == n for r in rows)):
        for c in controllers:
            for r in (x for x in rows if x["scenario"] == name and x["controller"] == c):
                vs = "-" if not flat.get(c) else f"{round(100 * r['speed_bl_min'] / flat[c]) or 0:.0f} %"
                seeds = r["seeds"]
                out.append(f"| {name} | {c} | {r['seed_set']} {seeds[0]}-{seeds[-1]} | "
                           f"{round(r['success'] * r['runs'])} of {r['runs']} | "
                           f"{_num(r['speed_bl_min'], '.2f')} ± {_num(r['speed_bl_min_sd'], '.2f')} | {vs} | "
                           f"{_num(r['time_to_pass_s'], '.1f')} | {_num(r['rule_margin'], '+.2f')} {r['margin_unit']} | "
                           f"{r['rule']} |")
    items = ladders(rows, load_scenarios("all"))
    if items:
        out += ["", "Each ladder's hardest rung (of those run) passed in 5 of 6 held-out seeds, every easier one too:",
                "", "| ladder | " + " | ".join(controllers) + " |",
                "|---|" + "---|" * len(controllers)]
        for name in dict.fromkeys(it["ladder"] for it in items):
            cells = []
            for c in controllers:
                it = next((x for x in items if x["ladder"] == name and x["controller"] == c), None)
                cells.append("-" if it is None else "none" if it["hardest"] is None else f"{it['hardest']:g}")
            unit = next(it["unit"] for it in items if it["ladder"] == name)
            out.append(f"| {name} ({unit}) | " + " | ".join(cells) + " |")
    return out


def perf_section() -> list[str]:
    d = _load(PERF)
    field = d["field"][1]  # the default run's
    out = [f"Performance (`wormfield perf --json {PERF}`, device {d['device']}, {d['precision']}; each rate against "
           f"its baseline in the same run):",
           f"the default run's field ({field['case'][4:9]}) {field['taichi_steps_s']:,.0f} steps/s, "
           f"{field['ratio']:.1f}x its NumPy reference (the table in the file).",
           ]
    out += ["", "| body alone, solver | substep (ms) | simulated s / wall s | vs jacobi | ns per spring-substep |",
            "|---|---|---|---|---|"]
    # the default mesh under each solver at its own substep
    for r in [r for r in d["body"] if r["case"].startswith("12 x 28,") and " at " not in r["case"]]:
        out.append(f"| {r['case']} | {1e3 * r['dt']:g} | {r['realtime']:.1f} | {r['vs_jacobi']:.2f}x "
                   f"| {r['ns_spring_substep']:.1f} |")
    out += ["", "| coupled run | simulated s / wall s |", "|---|---|"]
    for r in d["coupled"]:
        out.append(f"| {r['case']} | {r['realtime']:.2f} |")
    out += ["", "Worms in a batch, worm-seconds per wall second: " + ", ".join(
        f"{r['batch']} worm{'s' if r['batch'] > 1 else ''} {r['worm_seconds_per_s']:.2f} ({r['vs_one']:.2f}x)"
        for r in d["batch"]) + "."]
    return out


def section() -> str:
    return "\n".join([BEGIN, *bench_section(), "", *perf_section(), END])


def replace_in(text: str, new: str) -> str:
    a, b = text.index(BEGIN), text.index(END) + len(END)
    return text[:a] + new + text[b:]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true",
                    help="write the suite's tables and figures, and the section in README.md")
    args = ap.parse_args()
    if not args.write:
        print(section())
        return
    from wormfield.experiments.bench import report

    folder = os.path.join(ROOT, os.path.dirname(BENCH))
    written = report(folder)  # the suite's results.md and figures, from its results.json
    print(f"wrote {os.path.relpath(folder, ROOT)}/results.md, "
          + ", ".join(os.path.basename(f) for f in written["files"]))
    path = os.path.join(ROOT, "README.md")
    with open(path) as fh:
        text = fh.read()
    with open(path, "w") as fh:
        fh.write(replace_in(text, section()))
    print(f"wrote the results section of {path}")


if __name__ == "__main__":
    main()
