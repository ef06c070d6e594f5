"""Where on the head ring the facing-back pushes land (``sensors.head.head_touch``), run by
run: their force's share by depth below the ring's centre (tenths of its radius; above
it), and the records' share pitched above 0.1 (sensors/CALIBRATION.md, "At the 10 cm step").

    python studies/sensors/probe_head_touch.py RUN.mcap [RUN.mcap ...]
"""

import argparse

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", metavar="RUN.mcap")
    a = ap.parse_args()
    from wormfield.logs.reader import read_run
    from wormfield.mechanics import geometry, params
    from wormfield.sensors.head import LEDGE_DEPTH, head_touch

    g = geometry.build(params.BodyParams())
    print(f"facing-back force on the head ring by depth below its centre (radii; the reflex counts > {LEDGE_DEPTH}):\n"
          f"{'run':>44} {'above':>6} " + " ".join(f"{k / 10:4.1f}-" for k in range(10)) + "  pitched")
    for path in a.runs:
        run = read_run(path)
        x, f = (np.stack([v for _, v in records]).astype(np.float64) for records in (run.nodes(), run.normal_forces()))
        facing, depth, _ = head_touch(g, x, f)
        bins = np.histogram(np.clip(depth, 0.0, 1.0), bins=10, range=(0.0, 1.0), weights=facing * (depth >= 0))[0]
        share = np.append((facing * (depth < 0)).sum(), bins) / max(facing.sum(), 1e-300)
        pitched = np.mean([m.pitch > 0.1 for _, m in run.messages["/control/descending"]])
        print(f"{path.split('/')[-1][-44:]:>44} " + " ".join(f"{v:5.2f}" for v in share) + f"  {pitched:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
