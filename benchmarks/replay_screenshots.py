"""Screenshots of replays, as a user sees them in the viewer: each run's MCAP file is
replayed into a headless rerun viewer (``rerun --headless``; on a machine without a
GPU it renders through lavapipe), which saves a PNG once everything has arrived.

    python benchmarks/replay_screenshots.py RUN.mcap OUT.png [RUN.mcap OUT.png ...] [--size 1400x800]

The README's replay figures: ``docs/figures/replay_*.png`` of the runs named there.
"""

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def screenshot(mcap: str, png: str, settle_s: float) -> None:
    import signal

    from rerun.experimental import ViewerClient

    from wormfield.logs.live import Viewer, free_port
    from wormfield.logs.reader import read_run
    from wormfield.logs.replay import replay

    viewer = Viewer(port=free_port(), headless=True, start_timeout_s=60)
    viewer.start()
    try:
        counts = replay(read_run(mcap), spawn=True, viewer=viewer)  # returns once all was sent
        time.sleep(settle_s)  # the viewer ingests what it received
        ViewerClient(viewer.url).save_screenshot(os.path.abspath(png))
        print(f"{mcap}: {counts['mesh']} frames -> {png}")
    finally:
        import rerun as rr

        rr.disconnect()
        os.killpg(viewer.process.pid, signal.SIGKILL)
        viewer.process.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pairs", nargs="+", metavar="RUN.mcap OUT.png")
    ap.add_argument("--settle", type=float, default=5.0, help="seconds the viewer gets to take the data in")
    args = ap.parse_args()
    if len(args.pairs) % 2:
        ap.error("give pairs of RUN.mcap OUT.png")
    for mcap, png in zip(args.pairs[::2], args.pairs[1::2]):
        screenshot(mcap, png, args.settle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
