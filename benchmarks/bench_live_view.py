"""The live view's cost: the default run's wall time with ``--view`` against without,
measured side by side (in turn, ``--repeats`` times each, the best of each kept).

    python benchmarks/bench_live_view.py [--duration 10] [--repeats 3] [--out FILE.json]

The view streams to a rerun server on this machine that saves what it receives (``rerun
--bind 127.0.0.1 --port P --save FILE``): what is measured is the run's own cost of
building and sending the entities, not the drawing, which a viewer does in its own
process (and, on a machine without a GPU, in software on the same cores).
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def timed_run(duration: float, out: str, url: str | None) -> float:
    cmd = [sys.executable, "-m", "wormfield.cli", "run", "--duration", str(duration), "--quiet", "--json",
           "--force", "--out", out] + (["--view", "--connect", url] if url else [])
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"bench_live_view: {' '.join(cmd)} failed:\n{r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])["wall_s"]


def main() -> int:
    from wormfield.logs.live import free_port, viewer_command, wait_for_port

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default 10)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each kind, in turn (default 3)")
    ap.add_argument("--out", help="write the figures as JSON here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        server = subprocess.Popen([viewer_command()[0], "--bind", "127.0.0.1", "--port", str(port), "--save",
                                   os.path.join(tmp, "live.rrd")], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            if not wait_for_port("127.0.0.1", port, 30):
                sys.exit("bench_live_view: the rerun server did not start")
            url = f"rerun+http://127.0.0.1:{port}/proxy"
            timed_run(1.0, os.path.join(tmp, "warm.mcap"), None)  # kernels compiled into the cache first
            without, with_view = [], []
            for k in range(args.repeats):
                without.append(timed_run(args.duration, os.path.join(tmp, "a.mcap"), None))
                with_view.append(timed_run(args.duration, os.path.join(tmp, "b.mcap"), url))
                print(f"repeat {k + 1}: without {without[-1]:.2f} s, with the view {with_view[-1]:.2f} s")
        finally:
            os.killpg(server.pid, signal.SIGKILL)  # the group: `rerun` wraps the binary; its file is not needed
            server.wait()
    result = dict(duration_s=args.duration, repeats=args.repeats, wall_s_without=min(without),
                  wall_s_with_view=min(with_view), ratio=min(with_view) / min(without),
                  command="python benchmarks/bench_live_view.py " + " ".join(sys.argv[1:]))
    print(f"the default run, {args.duration:g} s simulated: {result['wall_s_without']:.2f} s without the view, "
          f"{result['wall_s_with_view']:.2f} s with it (x{result['ratio']:.2f}; best of {args.repeats})")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(result, fh, indent=2)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
