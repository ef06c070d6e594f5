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
