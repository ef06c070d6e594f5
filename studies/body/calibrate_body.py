"""Calibrate the body's stiffnesses: sag under its own weight against slip when crawling.

    python studies/body/calibrate_body.py [--soft] [--set key=value ...]

For each candidate (the default, and the variations in CANDIDATES) it measures:
- sag: how far the top of the tube drops under its weight after 5 s at rest (fraction of
  the diameter);
- speed / theory: prescribed wave (0.67 body lengths, 0.5 Hz, full amplitude) on mu = 1
  ground, 2 s to settle and 6 s measured; the centre of mass's speed over the theory's
  no-slip speed (wave speed times the sections' mean strain along the body,
  ``observe.section_strain``);
- weight on wide sections: the share of the normal force on rings whose squeeze
  activation is below 0.2 (the squeezed ones should be lifted).
The default body, solved as it was calibrated (``body.solver = "jacobi"`` at 0.25 ms);
its candidate substep of 2 ms is replaced by 0.5 ms (beyond it the body's motion is
chaotic). ``--soft``: the same for the soft body (``mechanics.params.SOFT_BODY``
at its substep of 1 ms, the 2 ms candidate as it is). The tables in
mechanics/CALIBRATION.md are this command's output.
"""

from __future__ import annotations

import argparse

import numpy as np

CANDIDATES = [
    dict(),
    dict(ring_bending_compliance=1e-3),
    dict(jacobi_omega=0.5),
    dict(fiber_passes=1),
    dict(dt=2e-3),  # the substep, not a body parameter
    dict(end_cap_chords="quarter"),  # the end caps over a quarter turn only (default: discs)
    dict(end_cap_compliance=2e-4),  # softer discs (default: as stiff as the rings' bending)
    dict(end_cap_compliance=1e-3),
    dict(actuator_tau=0.04),  # the actuators' lag (default 50 ms), faster
    dict(actuator_tau=0.035),
    dict(actuator_tau=0.03),
    dict(actuator_tau=0.025),
    dict(actuator_tau=0.02),
]


def sag(params, dt) -> float:
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build

    g = build(params)
    b = Body(g, dt=dt)
    b.step(int(round(5.0 / dt)))
    top = b.positions()[0][:, 2].max() - params.node_radius
    return 1.0 - top / (2 * params.radius)


def crawl_record(params, dt, amplitude=1.0, wavelength=0.67, frequency=0.5, mu=1.0) -> dict:
    """The prescribed wave's crawl of ``calibrate``'s measure, every 10 ms after 2 s: the
    rings' axial centres ``ring_x`` (m), the sections' strain along the body ``section``
    (samples, rings - 1; ``observe.section_strain``), the longitudinal springs' strain
    ``surface`` and the normal forces ``normal`` (N), each (samples, rings), the
    commanded squeeze ``squeeze``, ``dt`` the samples' interval (s); ``speed`` (m/s, the
    centre of mass's), ``wave_speed`` V (m/s), ``waves_on_body`` and ``predicted``, eq.
    3's no-slip speed from the sections' strain relative to the rest length."""
    from wormfield.mechanics import observe, prescribed, theory
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build
    from wormfield.mechanics.params import ContactParams

    g = build(params)
    b = Body(g, ContactParams(mu_static=mu, mu_kinetic=0.8 * mu), dt=dt)
    R, S = g.grid
    n = int(round(0.01 / dt))
    rec = {"ring_x": [], "section": [], "surface": [], "normal": [], "squeeze": []}
    x0 = t0 = None
    for k in range(800):
        t = 0.01 * k
        circ, long = prescribed.wave(R, S, t, amplitude, wavelength, frequency)
        b.set_activation(circ, long)
        b.step(n)
        if t >= 2.0:
            x = b.positions()
            if x0 is None:
                x0, t0 = observe.centre_of_mass(x)[0], b.time
            rec["ring_x"].append(observe.ring_centres(g, x)[0, :, 0])
            rec["section"].append(observe.section_strain(g, x)[0])
            rec["surface"].append(observe.axial_strain(g, x)[0].mean(axis=1))
            rec["normal"].append(b.contacts()[1][0, :, 2].reshape(R, S).sum(axis=1))
            rec["squeeze"].append(circ[:, 0])
    rec = {k: np.array(v) for k, v in rec.items()}
    rec["dt"] = 0.01  # s between samples
    rec["speed"] = (observe.centre_of_mass(b.positions())[0][0] - x0[0]) / (b.time - t0)
    rec["wave_speed"] = theory.wave_speed(wavelength * params.length, frequency)
    rec["waves_on_body"] = 1.0 / wavelength
    rec["predicted"] = theory.predicted_speed(rec["section"], rec["wave_speed"])
    return rec


def crawl(params, dt, **wave):
    """(speed, eq. 3's speed, the share of the normal force on rings squeezed below 0.2)."""
    rec = crawl_record(params, dt, **wave)
    normal, squeeze = rec["normal"], rec["squeeze"]
    wide = normal[squeeze < 0.2].sum() / normal.sum()
    return rec["speed"], rec["predicted"], wide


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="BodyParams field for an extra candidate, e.g. ring_compliance=5e-4")
    ap.add_argument("--soft", action="store_true", help="the soft body (mechanics.params.SOFT_BODY)")
    args = ap.parse_args(argv)
    from wormfield import runtime

    runtime.init("cpu", "f64")
    from wormfield.mechanics.params import SOFT_BODY, SOFT_SUBSTEP, SOLVER_SUBSTEP, BodyParams

    # the body as it was calibrated: the "jacobi" solver at its substep
    base, substep = (SOFT_BODY, SOFT_SUBSTEP) if args.soft else ({"solver": "jacobi"}, SOLVER_SUBSTEP["jacobi"])

    cands = list(CANDIDATES)
    if args.set:
        cands.append({k: float(v) for k, v in (s.split("=", 1) for s in args.set)})
    print(f"{'changed from the default':40s} {'sag':>6} {'speed m/s':>10} {'theory':>8} {'ratio':>6} {'wide':>6}")
    for kw in cands:
        body_kw = {k: v for k, v in kw.items() if k != "dt"}
        p = BodyParams(**{**base, **body_kw})
        dt = kw.get("dt", substep)
        if not args.soft and dt == 2e-3:
            dt, kw = 5e-4, {**kw, "dt": 5e-4}  # the default body's bound
        speed, predicted, wide = crawl(p, dt=dt)
        print(f"{str(kw or 'default'):40s} {100 * sag(p, dt):5.1f}% {speed:10.4f} {predicted:8.4f} "
              f"{speed / predicted:6.3f} {100 * wide:5.1f}%", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
