"""Every numeric config key at each closed end of its range (``config.RANGES``), run.

    python tools/range_ends.py [--duration 0.05] [--out tools/range_ends.txt]

Each case sets one key to one end of what a config allows, with what makes the key
count (the terrain kind that reads it, the prescribed mode for the prescribed wave's
keys, the feedback for the sensors'), and runs it for ``--duration`` simulated seconds
(at most; f32, the kernels compiled for each new body), its summary computed. A case
ends as "ran" ("unsound" where the body went unstable), "refused" (an InputError naming why: a combination the ranges alone cannot rule
out) or "FAULT" (any other exception: a bug). The table goes to stdout and ``--out``;
the exit code is 1 when any case faulted. ``tests/cli/test_hostile.py`` builds the same
cases' bodies, grounds and starts without Taichi (``cases``).
"""

from __future__ import annotations

import argparse
import sys


def cases() -> list[list[str]]:
    """The overrides of each case: the key at one end first, what makes it count after."""
    from wormfield import config

    default = config.Config()
    out = []
    for key, (lo, hi, lo_open) in config.RANGES.items():
        section, name = key.split(".")
        kind = type(getattr(getattr(default, section), name))
        given = []
        if section == "terrain":
            given = [f'terrain.kind="{k}"' for k, reads in config.Config.TERRAIN_READS.items() if name in reads][:1]
        elif section == "sensors":
            given = ["sensors.feedback=true"]
        elif section == "control" and name in config.Config.PRESCRIBED_ONLY:
            given = ['control.mode="prescribed"']
        for end in ([] if lo_open else [lo]) + [hi]:
            out.append([f"{key}={kind(end)!r}"] + given)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.05)
    ap.add_argument("--out", help="also write the table here")
    a = ap.parse_args()

    from wormfield import config, runtime
    from wormfield.errors import InputError
    from wormfield.metrics import Metrics
    from wormfield.simulation import Simulation

    runtime.init("cpu", "f32")
    lines, faults = [], 0
    for overrides in cases():
        try:
            cfg = config.load(None, overrides + ['simulation.precision="f32"'])
            sim = Simulation(cfg)
            metrics = Metrics(sim)
            metrics.add(sim.observe())
            # the run's first control steps (a duration case's own length is not run)
            sim.advance(max(1, min(round(a.duration / cfg.simulation.control_dt),
                                   round(cfg.simulation.duration / cfg.simulation.control_dt))))
            obs = sim.observe()
            problems = sim.problems(obs.positions)
            metrics.add(obs)
            metrics.summary()
            sim.close()
            verdict = "ran" if not problems else f"ran, unsound: {str(problems[0])[:80]}"
        except InputError as e:
            verdict = f"refused: {str(e)[:100]}"
        except Exception as e:  # noqa: BLE001 (what this tool is for)
            verdict, faults = f"FAULT: {type(e).__name__}: {str(e)[:100]}", faults + 1
        lines.append(f"{' '.join(overrides):70s} {verdict}")
        print(lines[-1], flush=True)
    lines.append(f"{len(lines)} cases, {faults} faults")
    print(lines[-1])
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(f"`python tools/range_ends.py --duration {a.duration:g}`\n\n" + "\n".join(lines) + "\n")
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main())
