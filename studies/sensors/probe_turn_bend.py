"""Can the body turn sharper by bending: the prescribed turn with the longitudinal
actuators of its turn side held contracted.

    python studies/sensors/probe_turn_bend.py [--bias 0.9] [--holds 0 0.5 1] [--duration 20] [--set KEY=VALUE ...]

A braided-mesh robot that steers by bending (Meshworm's longitudinal actuators on one
side) turns on the arc its body takes. Here the body alone runs the prescribed turn
(``control.pattern = "turn"``, ``--bias``) with, on the left sectors (weighted as the
turn weights its side, ``(1 + cos theta) / 2``), the longitudinal command raised by each
``--hold`` (clipped to 1). Prints each run's speed, heading change, turning radius
(path length over heading change, body lengths) and largest roll. ``--set`` changes the
body (for example ``body.longitudinal_compliance``, how strongly those actuators pull).
"""

import argparse
import math


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bias", type=float, default=0.9)
    ap.add_argument("--holds", type=float, nargs="+", default=[0.0, 0.5, 1.0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()

    import numpy as np

    from wormfield import config, runtime
    from wormfield.mechanics import prescribed
    from wormfield.run import simulate

    runtime.init("cpu", "f32")
    turn = prescribed.turn
    print(f"prescribed turn, bias {a.bias:g}, {a.duration:g} s, f32; {' '.join(a.set) or 'the default body'}")
    print("left hold  speed (BL/min)  heading (deg)  radius (BL)  largest roll (deg)")
    for hold in a.holds:
        def held(rings, sectors, t, amplitude, wavelength, frequency, bias, longitudinal=0.0, hold=hold):
            circ, long = turn(rings, sectors, t, amplitude, wavelength, frequency, bias, longitudinal)
            left = 0.5 * (1 + np.cos(prescribed.sector_angles(sectors)))
            return circ, np.clip(long + hold * left[None, :], 0.0, 1.0)

        prescribed.turn = held
        try:
            cfg = config.load(None, ['control.mode="prescribed"', 'control.pattern="turn"', f"control.bias={a.bias}",
                                     f"simulation.duration={a.duration}", *a.set])
            _, m, _, err = simulate(cfg)
        finally:
            prescribed.turn = turn
        s = m.summary()
        turned = abs(math.radians(s["heading_change_deg"]))
        radius = s["distance_m"] / cfg.body.length / turned if turned > 1e-9 else math.inf
        print(f"{hold:9.2f}  {s['speed_body_lengths_per_min']:13.2f}  {s['heading_change_deg']:13.1f}  {radius:11.2f}  "
              f"{s['largest_roll_deg']:18.1f}" + (f"  ({err})" if err else ""), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
