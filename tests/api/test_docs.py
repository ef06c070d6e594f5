"""The documents are for users of the project as it is: the README short, its results
section made from the committed result files, no tracked file speaking of rounds of work
or issue numbers."""

import os
import re
import subprocess
import sys

from tests.conftest import ROOT


def _tracked_text_files() -> list[str]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    keep = (".py", ".md", ".toml", ".txt", ".cfg", ".sh")
    return [p for p in out.splitlines() if p.endswith(keep) or p == ".ci/run"]


def test_the_readme_stays_short():
    with open(os.path.join(ROOT, "README.md")) as fh:
        assert len(fh.read().splitlines()) <= 250


def test_the_readme_results_are_the_result_files():
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "readme_results.py")],
                       capture_output=True, text=True, check=True)
    with open(os.path.join(ROOT, "README.md")) as fh:
        readme = fh.read()
    begin, end = "<!-- results: begin -->", "<!-- results: end -->"
    in_readme = readme[readme.index(begin):readme.index(end) + len(end)]
    assert in_readme == r.stdout.strip(), "run: python tools/readme_results.py --write"


def test_every_readme_figure_was_made_from_the_config_its_command_runs_now():
    """The README's figures are made by tools/readme_figures.py, which records each one's
    command and the hash of the config that command resolves to; a default changed since
    makes a figure stale. A second hash of one figure's command with a setting changed
    differs, so the hash reads the config."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("readme_figures", os.path.join(ROOT, "tools", "readme_figures.py"))
    figures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(figures)
    with open(os.path.join(ROOT, "README.md")) as fh:
        shown = set(re.findall(r"docs/figures/([\w.-]+\.png)", fh.read()))
    with open(figures.MANIFEST) as fh:
        made = json.load(fh)
    assert shown <= set(figures.FIGURES) and shown <= set(made), shown - set(made)
    stale = [name for name in sorted(shown)
             if made[name]["config_hash"] != figures.config_hash(*figures.FIGURES[name][1:])]
    assert not stale, f"{stale}: made from another config; run python tools/readme_figures.py --only {' '.join(stale)}"
    assert figures.config_hash(["run"]) != figures.config_hash(["run", "--duration", "7"])
    assert figures.config_hash(["run"], ("fields",)) == figures.config_hash(["run", "--duration", "7"], ("fields",))


def test_no_tracked_file_speaks_of_rounds_of_work_or_issue_numbers():
    # the words, spelt so that this file does not match them itself
    pattern = re.compile(r"\b(" + "ses" + r"sions?|" + "iss" + r"ue\s+#?\d+|" + "round" + r" of work)\b", re.I)
    found = []
    for path in _tracked_text_files():
        with open(os.path.join(ROOT, path), errors="replace") as fh:
            for n, line in enumerate(fh, 1):
                if pattern.search(line):
                    found.append(f"{path}:{n}: {line.strip()[:80]}")
    assert not found, "\n".join(found)
