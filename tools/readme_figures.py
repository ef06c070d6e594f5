"""Every figure the README shows, made again from the current checkout by one command.

    python tools/readme_figures.py [--only NAME ...] [--settle 5]

Each figure of ``FIGURES`` is a ``wormfield`` command: a run replayed into a headless
rerun viewer that saves what it shows (``logs.live.screenshot``; on a machine without a
GPU it renders through lavapipe), or a ``wormfield figure``. The figures go to
``docs/figures/``, and ``docs/figures/figures.json`` records each one's command, the
commit it was made at and a hash of the config its command resolves to
(``wormfield check`` with the same options; for the field's figures its ``fields``
section alone). ``tests/api/test_docs.py`` fails when a figure's config hash is no
longer what its command resolves to (a default changed since it was made): run this
again. A change of the code under an unchanged config is not caught; the commit says
which code made each figure.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import os
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # the checkout's wormfield, installed or not
FIGURES_DIR = os.path.join(ROOT, "docs", "figures")
MANIFEST = os.path.join(FIGURES_DIR, "figures.json")

# name -> (what it shows, the wormfield command line, the config sections it depends on:
# None for the whole config)
FIGURES = {
    "replay_default.png": ("the default run", ["run"], None),
    "replay_step.png": ("the feedback worm at the 5 cm step",
                        ["run", "--scenario", "step@0.05", "--controller", "feedback"], None),
    "replay_bend.png": ("the feedback worm in the bend", ["run", "--scenario", "bend", "--controller", "feedback"],
                        None),
    "fig6.png": ("the paper's Fig. 6", ["figure", "fig6"], ("fields",)),
    "phase.png": ("the (difference, sum) phase diagram", ["figure", "phase"], ("fields",)),
}


def config_hash(command: list[str], sections=None) -> str:
    """12 hex digits of the config ``command`` resolves to, as ``wormfield check`` with
    its config options prints it (values only: the notes are comments), or of its
    ``sections``: a ``run``'s options, the defaults for a ``figure``."""
    from wormfield import cli

    options = command[1:] if command[0] == "run" else []
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(["check", *options])
    if code != 0:
        raise SystemExit(f"wormfield check {' '.join(options)}: exit {code}")
    data = tomllib.loads(out.getvalue())
    if sections is not None:
        data = {s: data[s] for s in sections}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:12]


def make(name: str, settle: float, work: str) -> None:
    """Figure ``name`` of ``FIGURES``, into docs/figures/."""
    _, command, _ = FIGURES[name]
    png = os.path.join(FIGURES_DIR, name)
    wormfield = [sys.executable, "-m", "wormfield"]
    if command[0] == "figure":
        subprocess.run([*wormfield, *command, "--out", png, "--force"], check=True, cwd=ROOT)
        return
    mcap = os.path.join(work, os.path.splitext(name)[0] + ".mcap")
    subprocess.run([*wormfield, *command, "--out", mcap, "--quiet"], check=True, cwd=ROOT)
    from wormfield.logs.live import screenshot
    from wormfield.logs.reader import read_run

    counts = screenshot(read_run(mcap), png, settle)
    print(f"{name}: {counts['mesh']} frames of {mcap}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=sorted(FIGURES), help="these figures alone")
    ap.add_argument("--settle", type=float, default=5.0, help="seconds the viewer gets to take a replay in")
    args = ap.parse_args(argv)
    manifest = {}
    if os.path.exists(MANIFEST):
        with open(MANIFEST) as fh:
            manifest = json.load(fh)
    from wormfield.experiments.workers import code_version

    made_at = code_version()
    if made_at.endswith("+changes"):
        print(f"note: the checkout has uncommitted changes ({made_at}): the figures record it so", file=sys.stderr)
    with tempfile.TemporaryDirectory() as work:
        for name in args.only or FIGURES:
            what, command, sections = FIGURES[name]
            make(name, args.settle, work)
            manifest[name] = dict(shows=what, command="wormfield " + " ".join(command), commit=made_at,
                                  config_hash=config_hash(command, sections))
            with open(MANIFEST, "w") as fh:  # after each figure: what was made is kept
                json.dump(dict(sorted(manifest.items())), fh, indent=1)
                fh.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
