"""Where a crawl departs from eq. 3: the strain it stands on, and what slides under load.

    python studies/body/probe_slip.py [--set body.KEY=VALUE ...] [--set simulation.substep=S]
    python studies/body/probe_slip.py --neural [--set KEY=VALUE ...]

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
  drift of what stands on the ground (positive: forward), and its parts from the head
  ring, the tail ring and the rings between; each end ring's velocity while it carries
  more than 5 % of the weight; the ground's total normal force, its mean (the weight)
  and its range over the samples (the body's vertical accelerations as the rings widen
  and narrow under it, and the solver's contact impulses, read at one substep);
- the weight's share on the rings by their commanded squeeze, those rings' strain (the
  mean of the sections on either side) and their axial velocity weighted by their
  normal force (a loaded ring moving is a section dragged over the ground).
With ``--set`` the row of the changed body follows the default's (``wormfield run``'s
``body.`` keys, for example ``--set body.actuator_tau=0.025``). ``--neural``: the same
for the closed loop instead (the config's defaults with any ``--set``, f64, 12 s, the
last 8 s measured; V measured from the squeeze as ``Metrics.wave_speed`` does).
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
    velocity = np.gradient(rec["ring_x"], rec["dt"], axis=0)
    ring_strain = np.concatenate([section[:, :1], 0.5 * (section[:, 1:] + section[:, :-1]), section[:, -1:]], axis=1)
    bins = []
    for lo, hi in zip(SQUEEZE_BINS[:-1], SQUEEZE_BINS[1:]):
        on = (rec["squeeze"] >= lo) & (rec["squeeze"] < hi)
        load = normal[on].sum()
        bins.append((lo, hi, load / normal.sum(), ring_strain[on].mean(),
                     (normal[on] * velocity[on]).sum() / load if load > 0 else float("nan")))
    drift = (weight * velocity).mean(axis=0)  # each ring's part of the anchors' velocity
    ends = (("head", 0), ("tail", -1))
    loaded = {end: velocity[weight[:, k] > 0.05, k].mean() for end, k in ends}
    end_share = {end: (weight[:, k].mean(), weight[:, k].max()) for end, k in ends}
    total = normal.sum(axis=1)
    return dict(speed=rec["speed"], predicted=rec["predicted"], mean_strain=mean_strain,
                surface=V * rec["surface"][:, 2:-2].mean(), standing=standing,
                from_standing=V * (mean_strain - standing), anchor_velocity=drift.sum(),
                drift_parts=(drift[0], drift[-1], drift[1:-1].sum()), end_loaded=loaded,
                end_share=end_share, total_normal=(total.mean(), total.min(), total.max()),
                waves_on_body=rec["waves_on_body"], bins=bins)


def report(name: str, d: dict) -> None:
    v = d["speed"]
    print(f"{name}")
    print(f"  speed {v:.4f} m/s, {d['waves_on_body']:.2f} waves on the body")
    print(f"  eq. 3 from the rest length {d['predicted']:.4f} m/s: ratio {v / d['predicted']:.3f} "
          f"(from the longitudinal springs' strain {d['surface']:.4f}: {v / d['surface']:.3f})")
    print(f"  mean strain {d['mean_strain']:.4f}, standing strain {d['standing']:.4f} "
          f"({d['standing'] / d['mean_strain']:.1%} of the mean)")
    print(f"  eq. 3 from the standing strain {d['from_standing']:.4f} m/s: ratio {v / d['from_standing']:.3f}")
    head, tail, between = (1e3 * p for p in d["drift_parts"])
    print(f"  anchor velocity {d['anchor_velocity'] * 1e3:+.2f} mm/s: head ring {head:+.2f}, tail ring "
          f"{tail:+.2f}, the rings between {between:+.2f}")
    print(f"  the end rings' velocity while loaded: head {d['end_loaded']['head'] * 1e3:+.1f} mm/s, "
          f"tail {d['end_loaded']['tail'] * 1e3:+.1f} mm/s")
    (hm, hx), (tm, tx) = d["end_share"]["head"], d["end_share"]["tail"]
    print(f"  the end rings' share of the weight: head {hm:.1%} on average (at most {hx:.1%}), "
          f"tail {tm:.1%} ({tx:.1%})")
    mean, low, high = d["total_normal"]
    print(f"  the ground's normal force {mean:.2f} N on average, {low:.2f} to {high:.2f} N")
    print("  commanded squeeze   weight share   strain   loaded velocity, mm/s")
    for lo, hi, share, eps, vel in d["bins"]:
        print(f"  {lo:4.2f} to {min(hi, 1.0):4.2f}       {share:8.1%}      {eps:.4f}   {vel * 1e3:+8.2f}")


def neural_record(sets: list[str], seconds: float = 12.0, warmup: float = 4.0) -> dict:
    """``crawl_record``'s samples from the closed loop (every control step after
    ``warmup``), V from the squeeze's kymograph as ``Metrics.wave_speed`` measures it."""
    from wormfield import config
    from wormfield.fields.analysis import wave_stats
    from wormfield.mechanics import observe
    from wormfield.simulation import Simulation

    sim = Simulation(config.load(None, [f"simulation.duration={seconds}", *sets]))
    g = sim.geometry
    rec = {"ring_x": [], "section": [], "surface": [], "normal": [], "squeeze": []}
    com = []
    while sim.t < seconds - 1e-9:
        sim.control_step()
        if sim.t >= warmup - 1e-9:
            o = sim.observe()
            rec["ring_x"].append(observe.ring_centres(g, o.positions)[0, :, 0])
            rec["section"].append(observe.section_strain(g, o.positions)[0])
            rec["surface"].append(o.axial_strain[0].mean(axis=1))
            rec["normal"].append(o.f_normal[0][:, 2].reshape(g.grid).sum(axis=1))
            rec["squeeze"].append(o.act_c[0].mean(axis=1))
            com.append(observe.centre_of_mass(o.positions)[0, 0])
    rec = {k: np.array(v) for k, v in rec.items()}
    rec["dt"] = sim.cfg.simulation.control_dt
    rec["speed"] = (com[-1] - com[0]) / (rec["dt"] * (len(com) - 1))
    stats = wave_stats(rec["squeeze"], rec["dt"], margin=0.05)
    rec["wave_speed"] = stats.phase_velocity * g.params.ring_spacing
    rec["waves_on_body"] = stats.waves_on_body
    rec["predicted"] = theory.predicted_speed(rec["section"], rec["wave_speed"])
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a body parameter for a second row (body.KEY=VALUE), or with --neural "
                         "any key of the run's config, as `wormfield run --set` takes it")
    ap.add_argument("--neural", action="store_true", help="the closed loop's crawl instead")
    args = ap.parse_args(argv)
    bad = [s for s in args.set if not s.startswith(("body.", "simulation.substep="))]
    if bad and not args.neural:
        ap.error(f"--set {bad[0]!r}: only body.KEY=VALUE and simulation.substep=S change the prescribed "
                 f"crawl's body")
    from wormfield import config, runtime

    runtime.init("cpu", "f64")
    try:
        if args.neural:
            report("closed loop " + " ".join(args.set), decompose(neural_record(args.set)))
            return 0
        rows = [("default", [])] + ([(" ".join(args.set), args.set)] if args.set else [])
        for name, sets in rows:
            cfg = config.load(None, sets)
            report(name, decompose(crawl_record(cfg.body, dt=cfg.simulation.substep)))
    except config.ConfigError as e:
        ap.error(str(e))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
