"""Recording and replay: the MCAP contract, exact round trip, crash recovery,
bad files, and the rerun recording read back with rerun's own API."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from wormfield import config
from wormfield.run import simulate
from wormfield.logs.reader import read_run
from wormfield.logs.recorder import Recorder, point_cloud
from tests.cli.test_cli import wormfield
from tests.conftest import ROOT

GROUPS, POPS = ("circumferential", "longitudinal"), ("E", "Ia", "Ip")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run.mcap"
    r = wormfield("run", "--duration", "2", "--quiet", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_a_run_follows_the_recording_contract(recorded):
    run = read_run(str(recorded))
    assert not run.truncated
    expected = {"/body/nodes": "foxglove.PointCloud", "/log": "foxglove.Log",
                "/body/contacts": "wormfield.Contacts", "/control/descending": "wormfield.Descending",
                "/metrics": "wormfield.Metrics", "/world/terrain": "wormfield.Terrain"}
    expected.update({f"/fields/{g}/{p}": "foxglove.RawImage" for g in GROUPS for p in POPS})
    for topic, schema in expected.items():
        assert run.schemas[topic] == schema, topic
    assert any(t.startswith("/sensors/") for t in run.messages)
    # 2 s at log.every = 10 control steps of 10 ms: t = 0, 0.1, ..., 2.0
    assert len(run.messages["/body/nodes"]) == 21
    times = [t for t, _ in run.messages["/metrics"]]
    assert times == sorted(times) and times[-1] == 2_000_000_000
    pc = run.messages["/body/nodes"][0][1]
    assert [f.name for f in pc.fields][:3] == ["x", "y", "z"] and pc.frame_id == "world"
    im = run.messages["/fields/circumferential/E"][0][1]
    assert (im.height, im.width, im.encoding) == (229, 8, "32FC1")
    assert {"config", "run"} <= set(run.metadata)
    assert config.from_dict(__import__("tomllib").loads(run.metadata["config"]["toml"])).simulation.duration == 2.0
    topo = json.loads(run.attachments["mesh_topology.json"])
    assert topo["nodes"] == 336 and len(topo["triangles"]) > 0
    ((t_ns, ground),) = run.messages["/world/terrain"]  # once, at t = 0
    assert t_ns == 0 and ground.kind == "flat"


@pytest.mark.parametrize("kind", ["rough", "patch", "slope"])
def test_the_terrain_message_gives_back_the_ground(kind, tmp_path):
    """The ground read back from the file is the ground run on: heights (float32 in the
    file: within 1e-8 m of centimetres) and friction at points between the grid's cells."""
    from wormfield.logs.recorder import ground_of
    from wormfield.simulation import make_terrain

    ground = make_terrain(config.Terrain(kind=kind, slope_deg=12.0, seed=3))
    path = str(tmp_path / "t.mcap")
    rec = Recorder(path, "", {"seed": 0}, {"triangles": []}, ground)
    rec.write("/body/nodes", point_cloud(np.zeros((3, 3)), 0.0), 0.0, 0)  # what makes it a run's file
    rec.close()
    back = ground_of(read_run(path).messages["/world/terrain"][0][1])
    x, y = np.random.default_rng(0).uniform([-1.2, -1.6], [4.2, 1.6], size=(500, 2)).T
    assert back.kind == kind
    assert np.abs(back.height(x, y) - ground.height(x, y)).max() < 1e-8
    assert np.array_equal(back.friction_scale(x, y), ground.friction_scale(x, y))


CHECKER = os.path.join(ROOT, "..", "shared", "tools", "check_mcap.py")


def test_a_run_passes_the_contract_checker(recorded):
    """The contract's own checker, an implementation independent of this project's
    reader; it lies beside the checkout (where CI puts it), not in it."""
    if not os.path.exists(CHECKER):
        pytest.skip(f"the contract checker is not at {CHECKER}")
    chk = subprocess.run([sys.executable, CHECKER, str(recorded)], capture_output=True, text=True)
    assert chk.returncode == 0, chk.stdout


def test_what_is_logged_equals_what_the_simulation_held(tmp_path):
    cfg = config.load(None, ["simulation.duration=0.3", "log.every=5"])
    held = []
    path = str(tmp_path / "rt.mcap")
    rec = Recorder(path, config.to_toml(cfg), {"seed": 0}, {"triangles": []})

    def record(sim, row):
        obs = sim.last_observation
        pops, sensors = sim.logged_maps(obs)
        held.append((obs.t, obs.positions[0].copy(), {k: v.copy() for k, v in pops.items()}, row["speed"]))
        rec.record(obs.t, sim.steps, obs.positions[0], obs.in_contact[0], obs.f_normal[0], obs.f_friction[0],
                   pops, sensors, obs.descending[0], row)

    simulate(cfg, record=record)
    rec.close()
    run = read_run(path)
    nodes, speed = run.messages["/body/nodes"], run.messages["/metrics"]
    assert len(nodes) == len(held) == 7
    for (t, x, pops, v), (t_ns, pc), (_, m) in zip(held, nodes, speed):
        assert t_ns == round(t * 1e9)
        logged = np.frombuffer(pc.data, np.float32).reshape(-1, 3)
        assert np.array_equal(logged, x.astype(np.float32))  # float32 by the contract: exact
        assert m.speed == v
    last_E = run.messages["/fields/longitudinal/Ip"][-1][1]
    assert np.array_equal(np.frombuffer(last_E.data, np.float32).reshape(229, 8),
                          held[-1][2][("longitudinal", "Ip")].astype(np.float32))


def test_a_killed_run_replays_all_but_its_last_second(tmp_path):
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "wormfield.cli", "run", "--duration", "120", "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    reached, t0 = 0.0, time.time()
    buf = ""
    while time.time() - t0 < 120:
        ch = proc.stderr.read(1)
        if not ch:
            break
        buf += ch
        if ch == "\r" or ch == "\n":
            line, buf = buf, ""
            if " t " in line and "/120.00" in line and "sim s / wall s" in line:
                reached = float(line.split(" t ")[1].split("/")[0])
                rate = float(line.split("s  ")[1].split("sim s")[0])
                if reached > 4.0:
                    break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert reached > 4.0, "the run did not make progress"
    run = read_run(str(out))
    assert run.truncated
    # flushing is once a wall second, so the file holds all but about the last wall second's
    # simulated seconds (the rate the progress line read; half a second more for the kill)
    assert run.duration >= reached - 1.5 * rate - 0.5, (run.duration, reached, rate)
    r = wormfield("replay", str(out), "--save", str(tmp_path / "k.rrd"))
    assert r.returncode == 0, r.stderr
    assert "not finished" in r.stderr


def _flip(src, dst, offset):
    data = bytearray(src.read_bytes())
    data[offset] ^= 0xFF
    dst.write_bytes(bytes(data))


def test_a_corrupt_chunk_is_named_with_its_times_and_the_chunks_after_it_are_read(recorded, tmp_path):
    """One flipped byte in the middle of each chunk in turn: that chunk's messages are
    lost and reported with its time range (from the index), every other chunk's messages
    are read as they were; a flip in the summary loses nothing."""
    from mcap.reader import make_reader

    with open(recorded, "rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 2
    good = read_run(str(recorded))
    count = {t: len(m) for t, m in good.messages.items()}
    for k, c in enumerate(chunks):
        damaged = tmp_path / f"damaged{k}.mcap"
        _flip(recorded, damaged, c.chunk_start_offset + c.chunk_length // 2)
        run = read_run(str(damaged))
        assert not run.truncated
        assert [(a, b) for a, b, _ in run.corrupt] == [(c.message_start_time / 1e9, c.message_end_time / 1e9)]
        lost = [(topic, t) for topic, msgs in good.messages.items() for t, _ in msgs
                if t not in {u for u, _ in run.messages.get(topic, [])}]
        assert lost and all(c.message_start_time <= t <= c.message_end_time for _, t in lost)
        assert sum(len(m) for m in run.messages.values()) == sum(count.values()) - len(lost)
        if k == 0:
            r = wormfield("info", str(damaged))
            assert r.returncode == 0 and "is corrupt" in r.stderr and "damaged: 1 corrupt chunks" in r.stdout
    summary_flip = tmp_path / "summary.mcap"
    _flip(recorded, summary_flip, recorded.stat().st_size - 200)
    run = read_run(str(summary_flip))
    assert {t: len(m) for t, m in run.messages.items()} == count and not run.corrupt


def test_the_readers_own_fault_is_not_reported_as_a_damaged_file(recorded, monkeypatch):
    """A fault of the reader's code (here a KeyError in how it files a record) propagates
    as the bug it is; the file is whole, and calling it damaged would send the user to
    look for a broken disk."""
    from wormfield.logs import reader

    def broken(self, record):
        raise KeyError("a bug of the reader's")

    monkeypatch.setattr(reader._Records, "add", broken)
    with pytest.raises(KeyError, match="a bug of the reader's"):
        read_run(str(recorded))


def test_a_run_cut_before_its_first_record_is_named_as_cut_short(recorded, tmp_path):
    """A run's file cut before any record was written whole (its header, schemas and
    attachments only) is a wormfield run cut short, not "not a wormfield run"."""
    data = recorded.read_bytes()
    at = 8  # past the magic: records of opcode (1 byte), length (8, little-endian), content
    while data[at] != 0x06:  # the first chunk, where the messages begin
        at += 9 + int.from_bytes(data[at + 1:at + 9], "little")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:at + 100])  # into the first chunk: no message whole
    r = wormfield("info", str(cut))
    assert r.returncode == 2 and "cut short before its first record" in r.stderr, r.stderr
    assert "not a wormfield run" not in r.stderr and "Traceback" not in r.stderr


def test_bad_files_are_clear_errors(tmp_path):
    missing = wormfield("info", str(tmp_path / "none.mcap"))
    assert missing.returncode == 2 and "no such file" in missing.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"definitely not mcap")
    r = wormfield("replay", str(junk), "--save", str(tmp_path / "j.rrd"))
    assert r.returncode == 2 and "not an MCAP file" in r.stderr and not (tmp_path / "j.rrd").exists()
    from foxglove_schemas_protobuf.Log_pb2 import Log
    from mcap_protobuf.writer import Writer
    odd = tmp_path / "odd.mcap"
    with open(odd, "wb") as fh:
        w = Writer(fh)
        w.write_message("/something/else", Log(message="hi"), log_time=0, publish_time=0)
        w.finish()
    r = wormfield("info", str(odd))
    assert r.returncode == 2 and "/something/else" in r.stderr
    for res in (missing, r):
        assert "Traceback" not in res.stderr


def test_replay_writes_a_rerun_recording_with_mesh_fields_and_metrics(recorded, tmp_path):
    rrd = tmp_path / "run.rrd"
    r = wormfield("replay", str(recorded), "--save", str(rrd))
    assert r.returncode == 0, r.stderr
    from rerun.chunk import RrdReader
    paths = set(RrdReader(str(rrd)).store().schema().entity_paths())
    for p in ["/body/mesh", "/body/contacts", "/body/fibers", "/body/com_path", "/terrain",
              "/fields/circumferential/E", "/kymograph/longitudinal", "/metrics/speed", "/metrics/heading_deg",
              "/metrics/roll_deg", "/descending/turn", "/sensors/contact"]:
        assert p in paths, (p, sorted(paths))


def test_rerun_reads_the_mcap_file_itself(recorded, tmp_path):
    """rerun's own MCAP loader (the one behind `rerun RUN.mcap`) turns the Foxglove
    topics into points and images."""
    exe = os.path.join(os.path.dirname(sys.executable), "rerun")
    if not os.path.exists(exe):
        pytest.skip("the rerun binary is not next to this Python")
    rrd = tmp_path / "direct.rrd"
    r = subprocess.run([exe, "mcap", "convert", str(recorded), "-o", str(rrd)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    from rerun.chunk import RrdReader
    cols = {(str(c.entity_path), str(c.component_type)) for c in RrdReader(str(rrd)).store().schema().component_columns()}
    assert ("/body/nodes", "rerun.components.Position3D") in cols
    assert ("/fields/circumferential/E", "rerun.components.ImageBuffer") in cols
