"""Vulkan's work-group size (``runtime.VULKAN_BLOCK_DIM``) against throughput, side by side.

    python studies/device/vulkan_block_dim.py [--dims 128 1024] [--sizes 1 64] [--json FILE]

Taichi launches a loop over fixed bounds on Vulkan as one thread an element in groups of
the block size, so the size decides how large a batch can launch at all on a device that
allows 65,535 groups (wormfield/runtime.py) and how the small loops of a small batch
spread over the device. Each block size runs in a process of its own (Taichi fixes it at
``init``): the default coupled simulation's worm-seconds per wall second at each batch
size (``wormfield perf``'s batch table, its quick timing), then each size's ratio to the
first block size's. A batch whose launch the device refuses reads "refused" (on lavapipe
1,024 default worms at 128 threads a group; a row of 1,024 worms takes lavapipe several
minutes, a real GPU's table can go on to 4,096).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys


def child(dim: int, sizes: list[int]) -> None:
    """One block size's rows, as JSON on stdout: {batch: worm-seconds per wall second or None}."""
    from wormfield import runtime

    runtime.VULKAN_BLOCK_DIM = dim
    runtime.init("vulkan", "f32")
    from wormfield.experiments import perf

    rates = {}
    for B in sizes:
        try:
            (row,) = perf.batch_rows(quick=True, sizes=(B,))
            rates[B] = row["worm_seconds_per_s"]
        except RuntimeError as e:
            if runtime.LAUNCH_REFUSED not in str(e):
                raise
            rates[B] = None
    print("RATES " + json.dumps(rates))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dims", type=int, nargs="+", default=[128, 1024], help="threads a work group")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64], help="worms in the batch")
    ap.add_argument("--json", help="also write the rates here")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, args.sizes)
        return 0
    rates = {}
    for dim in args.dims:
        r = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", str(dim),
                            "--sizes", *map(str, args.sizes)], capture_output=True, text=True)
        line = [ln for ln in r.stdout.splitlines() if ln.startswith("RATES ")]
        if r.returncode != 0 or not line:
            print(f"block size {dim}: failed\n{r.stderr[-2000:]}", file=sys.stderr)
            return 1
        rates[dim] = {int(k): v for k, v in json.loads(line[0][len("RATES "):]).items()}
    base = args.dims[0]
    print("| threads a group | " + " | ".join(f"B = {B}" for B in args.sizes) + " |")
    print("|---|" + "---|" * len(args.sizes))
    for dim in args.dims:
        cells = []
        for B in args.sizes:
            v, b = rates[dim][B], rates[base][B]
            if v is None:
                cells.append("refused")
            else:
                cells.append(f"{v:.2f} worm-s/s" + (f" ({v / b:.2f}x)" if dim != base and b else ""))
        print(f"| {dim} | " + " | ".join(cells) + " |")
    print(f"(ratios against {base} threads a group, the same batch; device: Vulkan)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"device": "vulkan", "worm_seconds_per_s": rates}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
