"""Where the prescribed wave's crawl falls short of eq. 3: the strain the body stands on.

    python benchmarks/probe_slip.py [--set body.KEY=VALUE ...]

Eq. 3 assumes that a section touches the ground when its strain has returned to zero
(the paper: "if ground contact occurs at some other point in the cycle ... something must
slip"). The crawl of ``calibrate_body.py`` (0.67 body lengths, 0.5 Hz, full amplitude,
mu = 1, f64, 6 s measured) is split into:
- eq. 3 from the rest length: V times the sections' mean strain along the body
  (``observe.section_strain``), the theory check of ``calibrate_body.py`` and the tests;
  and from the longitudinal springs' strain (``observe.axial_strain``, which reads the
  surface between rings of different radii, longer than the section);
- ``standing strain``: the strain of the sections with both rings on the ground,
  weighted by the lesser of the two rings' normal forces: where one anchor hands the
  body on to the next (0 if it stood only on sections at their rest length);
- eq. 3 from the standing strain, V times (mean strain - standing strain): the speed of
  a body that never slips where it stands (the paper's derivation with the anchors'
  strain as its zero);
- ``anchor velocity``: the rings' axial velocity weighted by their normal force, the
  drift of what stands on the ground (positive: forward);
- the weight's share on the rings by their commanded squeeze, and those rings' strain
  (the mean of the sections on either side).
With ``--set`` the row of the changed body follows the default's (``wormfield run``'s
``body.`` keys, for example ``--set body.actuator_tau=0.025``).
"""

from __future__ import annotations

import argparse

import numpy as np

from calibrate_body import crawl_record

from wormfield.mechanics import theory

SQUEEZE_BINS = (0.0, 0.01, 0.03, 0.06, 0.1, 0.2, 1.01)


def decompose(rec: dict) -> dict:
    """The figures above from one ``crawl_record``."""
    normal, section, V = rec["normal"], rec["section"], rec["wave_speed"]
    mean_strain, standing = section.mean(), theory.standing_strain(section, normal)
    weight = normal / normal.sum(axis=1, keepdims=True)  # each sample's share by ring
    velocity = np.gradient(rec["ring_x"], 0.01, axis=0)
    ring_strain = np.concatenate([section[:, :1], 0.5 * (section[:, 1:] + section[:, :-1]), section[:, -1:]], axis=1)
    bins = []
    for lo, hi in zip(SQUEEZE_BINS[:-1], SQUEEZE_BINS[1:]):
        on = (rec["squeeze"] >= lo) & (rec["squeeze"] < hi)
        bins.append((lo, hi, normal[on].sum() / normal.sum(), ring_strain[on].mean()))
    return dict(speed=rec["speed"], predicted=rec["predicted"], mean_strain=mean_strain,
                surface=V * rec["surface"][:, 2:-2].mean(), standing=standing,
                from_standing=V * (mean_strain - standing),
                anchor_velocity=(weight * velocity).sum(axis=1).mean(), bins=bins)


def report(name: str, d: dict) -> None:
    v = d["speed"]
    print(f"{name}")
    print(f"  speed {v:.4f} m/s")
    print(f"  eq. 3 from the rest length {d['predicted']:.4f} m/s: ratio {v / d['predicted']:.3f} "
          f"(from the longitudinal springs' strain {d['surface']:.4f}: {v / d['surface']:.3f})")
    print(f"  mean strain {d['mean_strain']:.4f}, standing strain {d['standing']:.4f} "
          f"({d['standing'] / d['mean_strain']:.1%} of the mean)")
    print(f"  eq. 3 from the standing strain {d['from_standing']:.4f} m/s: ratio {v / d['from_standing']:.3f}")
    print(f"  anchor velocity {d['anchor_velocity'] * 1e3:+.2f} mm/s")
    print("  commanded squeeze   weight share   strain")
    for lo, hi, share, eps in d["bins"]:
        print(f"  {lo:4.2f} to {min(hi, 1.0):4.2f}       {share:8.1%}      {eps:.4f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="body.KEY=VALUE",
                    help="a body parameter for a second row, as `wormfield run --set` takes it")
    args = ap.parse_args(argv)
    bad = [s for s in args.set if not s.startswith("body.")]
    if bad:
        ap.error(f"--set {bad[0]!r}: only body.KEY=VALUE changes the crawl's body")
    from wormfield import config, runtime

    runtime.init("cpu", "f64")
    rows = [("default", [])] + ([(" ".join(args.set), args.set)] if args.set else [])
    for name, sets in rows:
        cfg = config.load(None, sets)
        report(name, decompose(crawl_record(cfg.body, dt=cfg.simulation.substep)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
