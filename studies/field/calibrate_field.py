"""Calibrate the neural field's open parameters (kernel widths, offset) against the paper's
claims, with the NumPy reference (no Taichi needed):

    python studies/field/calibrate_field.py [--quick] [--out FILE.json]

For each candidate (sigma_e, sigma_i, offset) it runs a grid of descending signals
(sum S = w_iae + w_ipe, difference D = w_iae - w_ipe) from the default initial pattern and
scores: the fraction of the grid where a pattern lives; whether D = 0 is static; whether
the temporal frequency rises with |D| (claim 3); the rank correlation of the number of
waves with S (claim 4) and with |D| (should be near 0: decoupled). Results go to stdout
as a table, and to ``--out`` as JSON. ``fields/CALIBRATION.md`` records what was chosen.
"""

from __future__ import annotations

import argparse
import itertools
import json

import numpy as np

from wormfield.fields.analysis import wave_stats
from wormfield.fields.params import FieldParams
from wormfield.fields.reference import ReferenceField

ALIVE_AMPLITUDE = 0.3  # a frame's interior must span this much of E's range to count


def measure(p: FieldParams, w_iae: float, w_ipe: float, t_total=400.0, t_record=150.0):
    """Wave statistics of the circumferential E over the last ``t_record`` time units."""
    f = ReferenceField(p)
    f.set_descending(w_iae, w_ipe)
    n_total, n_rec = int(round(t_total / p.dt)), int(round(t_record / p.dt))
    f.step(n_total - n_rec)
    kymo = np.empty((n_rec, p.n_axial))
    for k in range(n_rec):
        f.step(1)
        kymo[k] = f.X[0, 0, 0, :, 0]
    return wave_stats(kymo, p.dt)


def spearman(a, b) -> float:
    if len(a) < 3:
        return float("nan")
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    return float(np.corrcoef(ra, rb)[0, 1]) if np.std(ra) and np.std(rb) else 0.0


def score(p: FieldParams, sums, diffs):
    rows = []
    for s, d in itertools.product(sums, diffs):
        st = measure(p, 0.5 * (s + d), 0.5 * (s - d))
        rows.append(dict(sum=s, diff=d, alive=st.amplitude > ALIVE_AMPLITUDE,
                         waves=st.waves_on_body, freq=st.temporal_freq, v=st.phase_velocity))
    live = [r for r in rows if r["alive"]]
    static_ok = all(r["freq"] < 2e-4 for r in live if r["diff"] == 0)
    freq_rank = [spearman([r["diff"] for r in live if r["sum"] == s],
                          [r["freq"] for r in live if r["sum"] == s]) for s in sums]
    wave_sum = [spearman([r["sum"] for r in live if r["diff"] == d],
                         [r["waves"] for r in live if r["diff"] == d]) for d in diffs]
    wave_diff = [spearman([r["diff"] for r in live if r["sum"] == s],
                          [r["waves"] for r in live if r["sum"] == s]) for s in sums]
    return dict(alive=len(live) / len(rows), static=static_ok,
                freq_vs_diff=float(np.nanmean(freq_rank)), waves_vs_sum=float(np.nanmean(wave_sum)),
                waves_vs_diff=float(np.nanmean(wave_diff)), rows=rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer candidates")
    ap.add_argument("--out", help="write all results as JSON here")
    args = ap.parse_args(argv)
    sums, diffs = (1.6, 2.0, 2.4, 2.8), (0.0, 0.3, 0.6, 0.9)
    grid = dict(sigma_e=(6.0,), sigma_i=(12.0,), offset=(8,)) if args.quick else \
        dict(sigma_e=(4.0, 6.0), sigma_i=(10.0, 12.0, 16.0), offset=(6, 8, 12))
    results = []
    print(f"{'sigma_e':>7} {'sigma_i':>7} {'offset':>6} {'alive':>6} {'static':>6} "
          f"{'f~|D|':>6} {'n~S':>6} {'n~|D|':>6}")
    for se, si, off in itertools.product(*grid.values()):
        p = FieldParams(sigma_e=se, sigma_i=si, offset=off)
        r = score(p, sums, diffs)
        r.update(sigma_e=se, sigma_i=si, offset=off)
        results.append(r)
        print(f"{se:7.1f} {si:7.1f} {off:6d} {r['alive']:6.2f} {str(r['static']):>6} "
              f"{r['freq_vs_diff']:6.2f} {r['waves_vs_sum']:6.2f} {r['waves_vs_diff']:6.2f}", flush=True)
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(results, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
