"""The command line end to end, in subprocesses, with short durations."""

import json
import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT


def wormfield(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "wormfield.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout)


def summary_of(out: str) -> dict:
    line = [l for l in out.splitlines() if l.startswith("summary ")][-1]
    return json.loads(line[len("summary "):])


def test_run_default_prints_a_summary():
    r = wormfield("run", "--duration", "2", "--quiet")
    assert r.returncode == 0, r.stderr
    s = summary_of(r.stdout)
    assert s["simulated_s"] == pytest.approx(2.0) and s["mode"] == "neural"
    assert "body lengths / min" in r.stdout and "slip" in r.stdout


@pytest.mark.parametrize("args,needle", [
    (["--set", "simulation.durration=2"], "simulation.durration: not a known key"),
    (["--set", "control.mode=\"fast\""], "control.mode = 'fast': must be one of 'neural', 'prescribed'"),
    (["--set", "descending.turn=3"], "descending.turn = 3.0: must be >= -1 and <= 1"),
    (["--set", "fields.sigma_e=-1"], "fields.sigma_e = -1.0"),
    (["--set", "body.strands=5"], "body.strands = 5"),
    (["--set", "control.field_margin_head=120", "--set", "control.field_margin_tail=108"],
     "control.field_margin_head = 120 and control.field_margin_tail = 108: together must leave at least two"),
    (["--set", "sensors.around=\"left\""], "sensors.around = 'left': must be one of 'local', 'mean', 'mirror'"),
    (["--set", "nonsense"], "must be section.key=value"),
    (["/nonexistent.toml"], "not found"),
])
def test_bad_config_is_exit_2_with_a_named_key(args, needle):
    r = wormfield("run", *args, "--duration", "1", "--quiet")
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("kind, needle", [
    ("folder", "is a directory"),
    ("fifo", "not a regular file"),  # never opened: reading a FIFO would wait for a writer
    ("binary", "not a text file (byte 1 is not UTF-8)"),
    ("unreadable", "cannot be read (Permission denied)"),
])
def test_a_config_path_that_is_not_a_readable_toml_file_is_named(tmp_path, kind, needle):
    import os

    path = tmp_path / "c.toml"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "binary":
        path.write_bytes(b"\x00\xffbinary")
    else:
        if os.geteuid() == 0:
            pytest.skip("root reads any file")
        path.write_text("[simulation]\n")
        path.chmod(0)
    for command in ("check", "run"):
        r = wormfield(command, str(path), timeout=60)
        assert r.returncode == 2 and needle in r.stderr and str(path) in r.stderr, r.stderr[-2000:]
        assert "Traceback" not in r.stderr


def test_check_prints_the_resolved_config(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[descending]\nturn = 0.5\n[terrain]\nkind = \"slope\"\nslope_deg = 10.0\n")
    r = wormfield("check", str(p))
    assert r.returncode == 0, r.stderr
    assert "turn = 0.5" in r.stdout and 'kind = "slope"' in r.stdout and "n_axial = 229" in r.stdout
    # each key with its unit, from the comment beside its field
    assert "\nduration = 20.0  # s, simulated\n" in r.stdout and "\nlength = 0.7  # rest length of the tube, m" in r.stdout
    keys = [line for line in r.stdout.splitlines() if " = " in line]
    assert sum("#" in line for line in keys) > 0.8 * len(keys)
    # what check prints is itself a valid config
    q = tmp_path / "resolved.toml"
    q.write_text(r.stdout)
    assert wormfield("check", str(q)).returncode == 0


def test_unstable_run_exits_1_and_says_when_and_where():
    # the Jacobi body, whose passes a relaxation of 1.9 blows up
    r = wormfield("run", "--set", 'body.solver="jacobi"', "--set", "body.jacobi_omega=1.9", "--duration", "2", "--quiet")
    assert r.returncode == 1
    assert "unstable: t = " in r.stderr and "node" in r.stderr
    assert "Traceback" not in r.stderr


def test_an_unreadable_config_is_named_even_where_root_could_read_it(tmp_path, monkeypatch):
    """The unreadable case above skips as root (CI's user); here the open itself fails."""
    from wormfield import config as config_module

    path = tmp_path / "c.toml"
    path.write_text("[simulation]\n")

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(config_module, "open", refuse, raising=False)
    with pytest.raises(config_module.ConfigError, match=r"c\.toml'?: cannot be read \(Permission denied\)"):
        config_module.load(str(path))


@pytest.mark.parametrize("message,code,needle", [
    ("[runtime.cpp:launch_kernel@572] Dispatch error : RhiResult(not_supported)", 2,
     "the GPU device refused to launch a kernel this large"),
    ("something else went wrong", 3, "internal error: this is a bug"),
])
def test_a_launch_the_gpu_refuses_is_bad_input_and_other_runtime_errors_are_bugs(monkeypatch, capsys, message,
                                                                                  code, needle):
    """A Vulkan device refuses a loop over more elements than it allows in one launch
    (wormfield/runtime.py, VULKAN_BLOCK_DIM): a config too large for the device, exit 2
    with what to change; any other RuntimeError is a bug, exit 3 with its traceback."""
    from wormfield import cli

    def fail(args):
        raise RuntimeError(message)

    monkeypatch.setattr(cli, "cmd_check", fail)
    assert cli.main(["check"]) == code
    err = capsys.readouterr().err
    assert needle in err and ("fewer worms" in err) == (code == 2) and ("Traceback" in err) == (code == 3)


@pytest.mark.parametrize("error,code", [("input", 2), ("config", 2), ("bug", 3)])
def test_only_the_users_input_is_exit_2_a_value_error_of_the_library_is_a_bug(monkeypatch, capsys, error, code):
    """An InputError (ConfigError is one) is the user's: exit 2 in a line; a ValueError
    raised anywhere else is wormfield's own fault: exit 3 with its traceback."""
    from wormfield import cli, config
    from wormfield.errors import InputError

    raised = {"input": InputError("--out 'x': is a file"), "config": config.ConfigError("body.mass = -1"),
              "bug": ValueError("operands could not be broadcast together")}[error]

    def fail(args):
        raise raised

    monkeypatch.setattr(cli, "cmd_check", fail)
    assert cli.main(["check"]) == code
    err = capsys.readouterr().err
    assert str(raised) in err and ("Traceback" in err) == (code == 3)


def test_a_fifo_as_output_or_recording_is_refused_before_it_can_block(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    r = wormfield("run", "--duration", "0.1", "--quiet", "--out", str(fifo), "--force", timeout=120)
    assert r.returncode == 2 and "a FIFO" in r.stderr
    for command in (["info", str(fifo)], ["replay", str(fifo), "--save", str(tmp_path / "x.rrd")]):
        r = wormfield(*command, timeout=120)
        assert r.returncode == 2 and "a FIFO" in r.stderr, command


def test_info_gives_the_runs_distance_and_speed_as_its_summary_does(tmp_path):
    out = tmp_path / "r.mcap"
    run = wormfield("run", "--duration", "1", "--quiet", "--json", "--out", str(out))
    s = json.loads(run.stdout)
    line = [l for l in wormfield("info", str(out)).stdout.splitlines() if l.startswith("distance")][0]
    assert f"{s['distance_m']:.4f} m" in line and f"{s['speed_body_lengths_per_min']:.2f} body lengths / min" in line
