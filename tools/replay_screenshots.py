"""Screenshots of replays, as a user sees them in the viewer: each run's MCAP file is
replayed into a headless rerun viewer (``rerun --headless``; on a machine without a
GPU it renders through lavapipe), which saves a PNG once everything has arrived.

    python tools/replay_screenshots.py RUN.mcap OUT.png [RUN.mcap OUT.png ...]

The README's figures are made by ``tools/readme_figures.py``, which uses the same screenshot.
"""

import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pairs", nargs="+", metavar="RUN.mcap OUT.png")
    ap.add_argument("--settle", type=float, default=5.0, help="seconds the viewer gets to take the data in")
    args = ap.parse_args()
    if len(args.pairs) % 2:
        ap.error("give pairs of RUN.mcap OUT.png")
    from wormfield.logs.live import screenshot
    from wormfield.logs.reader import read_run

    for mcap, png in zip(args.pairs[::2], args.pairs[1::2]):
        counts = screenshot(read_run(mcap), png, args.settle)
        print(f"{mcap}: {counts['mesh']} frames -> {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
