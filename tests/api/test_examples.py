"""The programs of examples/ run as a user runs them (a process each, in a folder of
their own), short, and say what they should; the README's API example is one of them,
word for word."""

import os
import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT
from tests.cli.test_view import saving_rerun_server
from wormfield.logs.reader import read_run

EXAMPLES = os.path.join(ROOT, "examples")


def example(name: str, *args: str, cwd) -> str:
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *args], capture_output=True, text=True,
                       cwd=cwd, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def test_the_readmes_api_example_is_examples_two_worms_and_runs(tmp_path):
    readme = open(os.path.join(ROOT, "README.md")).read()
    block = re.search(r"```python\n(import wormfield\n.*?)```", readme, re.S).group(1)
    assert block in open(os.path.join(EXAMPLES, "two_worms.py")).read()
    out = example("two_worms.py", cwd=tmp_path)
    left, straight = out.strip().splitlines()[-1].strip("[]").split(", ")[::-1]
    assert float(left) > float(straight) + 1.0  # worm 1 turned left
    run = read_run(str(tmp_path / "two_worms.mcap"))
    assert abs(run.duration - 3.0) < 1e-9


def test_a_custom_terrain_is_crawled_and_recorded_and_read_with_plain_mcap(tmp_path):
    out = example("custom_terrain.py", "--duration", "1", "--out", "furrows.mcap", cwd=tmp_path)
    assert "over the furrows" in out
    run = read_run(str(tmp_path / "furrows.mcap"))
    (_, ground), = run.messages["/world/terrain"]
    assert ground.kind == "furrows" and min(ground.heights) < -0.019  # the furrows, 2 cm deep
    read = example("read_mcap.py", "furrows.mcap", cwd=tmp_path)
    assert "/body/nodes" in read and "centre of mass" in read and '"device"' in read


def test_a_batch_with_its_own_schedules_turns_each_worm_its_way(tmp_path):
    out = [line for line in example("descending_schedule.py", "--duration", "6", cwd=tmp_path).splitlines()
           if ": heading" in line]
    heading = {line.split(":")[0].strip(): float(line.split("heading")[1].split("deg")[0]) for line in out}
    assert heading["left from 2 s"] > heading["straight"] > heading["right 2-6 s"]


@pytest.mark.slow
def test_the_live_view_example_streams_to_a_viewer(tmp_path):
    """A rerun server saving what it receives stands in for the viewer."""
    rrd = tmp_path / "live.rrd"
    with saving_rerun_server(rrd) as url:
        out = example("live_view.py", "--duration", "0.5", "--connect", url, cwd=tmp_path)
    assert "streamed 0.5 s" in out and rrd.stat().st_size > 10_000
