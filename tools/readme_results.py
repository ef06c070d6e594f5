"""The README's results section, generated from the committed result files.

    python tools/readme_results.py            # print the section
    python tools/readme_results.py --write    # replace it in README.md

The section lies between the markers ``<!-- results: begin -->`` and ``<!-- results: end
-->``; ``tests/api/test_docs.py`` fails when the README's copy differs from what this
script makes of the files, so a figure in it can only come from a result file.
"""

from __future__ import annotations

import argparse
import json
import math
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = "studies/suite/bench/results.json"
PERF = "benchmarks/results/perf_cpu_f32.json"
BEGIN, END = "<!-- results: begin -->", "<!-- results: end -->"
CONTROLLERS = ("open_loop", "feedback", "sine")


def _load(rel: str) -> dict:
    with open(os.path.join(ROOT, rel)) as fh:
        return json.load(fh)


def _num(v, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def bench_section() -> list[str]:
    data = _load(BENCH)
    rows = {(r["scenario"], r["controller"]): r for r in data["table"]}
    scenarios = sorted({s for s, _ in rows})
    out = [f"The suite (`{data['command']}`, f32, copied into `{os.path.dirname(BENCH)}/`: every run",
           "in `results.json`, the full table with slip, cost of transport and time to goal in `results.md`,",
           "the paths in `trajectories.png`): speed along the initial heading in body lengths per minute",
           "(mean ± spread over seeds), heading change and largest roll in degrees, and the share of runs",
           "that succeeded (stable, never rolled past 90 degrees, not stuck, the goal reached in time).",
           "",
           "| scenario | runs | open loop | feedback | sine | heading (o / f) | largest roll (o / f) "
           "| success (o / f / s) |",
           "|---|---|---|---|---|---|---|---|"]
    for s in scenarios:
        r = [rows[(s, c)] for c in CONTROLLERS]
        speeds = [f"{_num(x['speed_bl_min'], '.2f')} ± {_num(x['speed_bl_min_sd'], '.2f')}" for x in r]
        heading = f"{_num(r[0]['heading_change_deg'], '.1f')} / {_num(r[1]['heading_change_deg'], '.1f')}"
        roll = f"{_num(r[0].get('largest_roll_deg'), '.1f')} / {_num(r[1].get('largest_roll_deg'), '.1f')}"
        success = " / ".join(f"{100 * x['success']:.0f} %" for x in r)
        out.append(f"| {s} | {r[0]['runs']} | {' | '.join(speeds)} | {heading} | {roll} | {success} |")
    return out


def perf_section() -> list[str]:
    d = _load(PERF)
    field = d["field"][1]  # the default run's
    out = [f"Performance (`wormfield perf --json {PERF}`, device {d['device']}, {d['precision']}; each",
           f"rate against its baseline measured in the same run): the default run's field ({field['case'][4:9]})",
           f"{field['taichi_steps_s']:,.0f} steps/s, {field['ratio']:.1f}x its NumPy reference (the table in the file).",
           ]
    out += ["", "| body alone, solver | substep (ms) | simulated s / wall s | vs jacobi | ns per spring-substep |",
            "|---|---|---|---|---|"]
    for r in d["body"][:2]:  # the default mesh under each solver
        out.append(f"| {r['case']} | {1e3 * r['dt']:g} | {r['realtime']:.1f} | {r['vs_jacobi']:.2f}x "
                   f"| {r['ns_spring_substep']:.1f} |")
    out += ["", "| coupled run | simulated s / wall s |", "|---|---|"]
    for r in d["coupled"]:
        out.append(f"| {r['case']} | {r['realtime']:.2f} |")
    out += ["", "| worms in a batch | worm-s per wall s | vs one worm |", "|---|---|---|"]
    for r in d["batch"]:
        out.append(f"| {r['batch']} | {r['worm_seconds_per_s']:.2f} | {r['vs_one']:.2f}x |")
    return out


def section() -> str:
    return "\n".join([BEGIN, *bench_section(), "", *perf_section(), END])


def replace_in(text: str, new: str) -> str:
    a, b = text.index(BEGIN), text.index(END) + len(END)
    return text[:a] + new + text[b:]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="replace the section in README.md")
    args = ap.parse_args()
    if not args.write:
        print(section())
        return
    path = os.path.join(ROOT, "README.md")
    with open(path) as fh:
        text = fh.read()
    with open(path, "w") as fh:
        fh.write(replace_in(text, section()))
    print(f"wrote the results section of {path}")


if __name__ == "__main__":
    main()
