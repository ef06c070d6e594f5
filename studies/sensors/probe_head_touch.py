"""Where on the head ring the pushes from surfaces facing back land, run by run: the
share of that force by the node's depth below the ring's centre.

    python studies/sensors/probe_head_touch.py RUN.mcap [RUN.mcap ...]

From a recording's nodes and contact forces (each record's forces its control step's
mean; the default body's head ring), the force that ``sensors.head.head_touch`` reads
as facing back, summed over the run in bins of a tenth of the ring's radius from its
centre's height (0) to its bottom (1), as shares; above the centre, its share in all;
last, the share of the records whose pitch in force is above 0.1 (the reflex acting).
The head's reflex counts only what lies deeper than ``LEDGE_DEPTH``: a step's face
meets the head's underside, a channel's wall its flank.
"""

import argparse

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", metavar="RUN.mcap")
    a = ap.parse_args()
    from wormfield.logs.reader import read_run
    from wormfield.mechanics.geometry import build
    from wormfield.mechanics.params import BodyParams
    from wormfield.sensors.head import LEDGE_DEPTH, head_touch

    g = build(BodyParams())
    print(f"facing-back force on the head ring by depth below its centre (radii; the reflex counts > {LEDGE_DEPTH}):")
    print(f"{'run':>44} {'above':>6} " + " ".join(f"{k / 10:4.1f}-" for k in range(10)) + "  pitched")
    for path in a.runs:
        run = read_run(path)
        x = np.stack([np.frombuffer(m.data, np.float32).reshape(-1, 3) for _, m in run.messages["/body/nodes"]])
        f = np.stack([np.asarray(m.normal_force, np.float64).reshape(-1, 3) for _, m in run.messages["/body/contacts"]])
        facing, depth, _ = head_touch(g, x.astype(np.float64), f)
        bins = np.histogram(np.clip(depth, 0.0, 1.0), bins=10, range=(0.0, 1.0), weights=facing * (depth >= 0))[0]
        share = np.append((facing * (depth < 0)).sum(), bins) / max(facing.sum(), 1e-300)
        pitched = np.mean([m.pitch > 0.1 for _, m in run.messages["/control/descending"]])
        print(f"{path.split('/')[-1][-44:]:>44} " + " ".join(f"{v:5.2f}" for v in share) + f"  {pitched:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
