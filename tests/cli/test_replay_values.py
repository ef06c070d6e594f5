"""The replay read back by rerun's own reader (``rerun.chunk.RrdReader``), not ours:
every entity's times on the ``sim_time`` timeline and its values are the recording's."""

import numpy as np
import pytest

from tests.cli.test_cli import wormfield
from tests.cli.test_view import rrd_columns
from wormfield.logs.reader import read_run


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    mcap, rrd = d / "run.mcap", d / "run.rrd"
    r = wormfield("run", "--duration", "1", "--quiet", "--out", str(mcap))
    assert r.returncode == 0, r.stderr[-2000:]
    r = wormfield("replay", str(mcap), "--save", str(rrd))
    assert r.returncode == 0, r.stderr[-2000:]
    columns = rrd_columns(rrd)  # entity -> (sim_time s, values)
    return read_run(str(mcap)), columns, mcap


def test_the_metrics_keep_their_times_and_values(replayed):
    run, columns, _ = replayed
    logged = run.messages["/metrics"]
    times, values = columns["/metrics/speed"]
    order = np.argsort(times)
    assert np.allclose(np.asarray(times)[order], [t / 1e9 for t, _ in logged], atol=1e-9, rtol=0)
    assert np.allclose([values[k][0] for k in order], [m.speed for _, m in logged])
    assert max(times) == pytest.approx(1.0)  # seconds, not ms or ns


def test_the_body_is_drawn_at_every_record(replayed):
    run, columns, _ = replayed
    times, _ = columns["/body/mesh"]
    assert sorted(times) == pytest.approx([t / 1e9 for t, _ in run.messages["/body/nodes"]], abs=1e-9)


def test_angles_are_plotted_in_degrees_and_the_descending_signals_as_logged(replayed):
    run, columns, _ = replayed
    logged = run.messages["/metrics"]
    times, values = columns["/metrics/heading_deg"]
    order = np.argsort(times)
    assert np.allclose([values[k][0] for k in order], [np.degrees(m.heading) for _, m in logged])
    _, w_iae = columns["/descending/w_iae"]
    assert {v[0] for v in w_iae} == {d.w_iae for _, d in run.messages["/control/descending"]}


def test_the_body_is_shaded_and_coloured_by_its_squeeze(tmp_path):
    """The mesh's normals are unit vectors pointing out of the tube (away from its ring's
    centre), and its colours follow each ring's squeeze: the most squeezed ring is
    drawn in the scale's top colour, a relaxed one in its bottom."""
    from wormfield import config
    from wormfield.logs.scene import SQUEEZE_RANGE, coloured, ring_squeeze, vertex_normals
    from wormfield.mechanics.geometry import build

    p = config.Config().body
    g = build(p)
    x = g.rest_positions.copy()
    rings, sectors = g.grid
    centres = x.reshape(rings, sectors, 3).mean(axis=1)
    n = vertex_normals(x, g.triangles)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    outward = x - np.repeat(centres, sectors, axis=0)
    assert (np.einsum("ij,ij->i", n[sectors:-sectors], outward[sectors:-sectors]) > 0).all()
    squeezed = x.reshape(rings, sectors, 3).copy()
    squeezed[5] = centres[5] + (squeezed[5] - centres[5]) * (1 - SQUEEZE_RANGE)
    s = ring_squeeze(squeezed.reshape(-1, 3), rings, sectors, p.radius)
    assert s[5 * sectors] == pytest.approx(SQUEEZE_RANGE, abs=1e-3) and abs(s[0]) < 1e-3
    c = coloured(s, 0.0, SQUEEZE_RANGE)
    assert (c[5 * sectors] == coloured(np.array([1.0]), 0.0, 1.0)[0]).all()
    assert (c[0] == coloured(np.array([0.0]), 0.0, 1.0)[0]).all()



def test_runs_side_by_side_keep_their_own_records_on_one_timeline(replayed, tmp_path):
    """Two files replayed together: each under its own prefix, each with its own run's
    times and values."""
    run, _, mcap = replayed
    other = tmp_path / "other.mcap"
    r = wormfield("run", "--duration", "0.5", "--quiet", "--set", "descending.turn=0.5", "--out", str(other))
    assert r.returncode == 0, r.stderr[-2000:]
    rrd = tmp_path / "both.rrd"
    r = wormfield("replay", str(mcap), str(other), "--save", str(rrd))
    assert r.returncode == 0 and "2 runs side by side" in r.stdout, r.stderr[-2000:]
    columns = rrd_columns(rrd)
    for prefix, (path, duration) in {"/runs/0_run": (mcap, 1.0), "/runs/1_other": (other, 0.5)}.items():
        times, values = columns[f"{prefix}/metrics/speed"]
        logged = read_run(str(path)).messages["/metrics"]
        order = np.argsort(times)
        assert max(times) == pytest.approx(duration)
        assert np.allclose([values[k][0] for k in order], [m.speed for _, m in logged])
        assert sorted(columns[f"{prefix}/body/mesh"][0]) == pytest.approx(
            [t / 1e9 for t, _ in read_run(str(path)).messages["/body/nodes"]], abs=1e-9)
    assert "/metrics/speed" not in columns  # nothing at the root but the view's coordinates


def test_a_run_figure_is_drawn_from_the_file(replayed, tmp_path):
    _, _, mcap = replayed
    out = tmp_path / "run.png"
    r = wormfield("figure", "run", str(mcap), "--out", str(out))
    assert r.returncode == 0 and out.stat().st_size > 10_000, r.stderr[-2000:]
    r = wormfield("figure", "run", "--out", str(tmp_path / "x.png"))
    assert r.returncode == 2 and "RUN.mcap" in r.stderr


def test_each_entity_is_the_archetype_a_user_sees_it_as(replayed, tmp_path):
    """What rerun's own reader finds in the recording: a shaded mesh for the body and
    the ground, lines for the fibers, points for contacts, images for the maps, scalars
    for the plots, z up at the root."""
    from rerun.chunk import RrdReader

    _, _, mcap = replayed
    rrd = tmp_path / "run.rrd"
    assert wormfield("replay", str(mcap), "--save", str(rrd)).returncode == 0
    found = {}
    for chunk in RrdReader(str(rrd)).stream():
        names = chunk.to_record_batch().schema.names
        found.setdefault(chunk.entity_path, set()).update(n.split(":")[0] for n in names if ":" in n)
    expected = {"/": "ViewCoordinates", "/body/mesh": "Mesh3D", "/terrain": "Mesh3D", "/body/fibers": "LineStrips3D",
                "/body/contacts": "Points3D", "/body/com_path": "LineStrips3D", "/fields/longitudinal/E": "Image",
                "/sensors/contact": "Image", "/kymograph/circumferential": "Image", "/metrics/roll_deg": "Scalars",
                "/descending/turn": "Scalars", "/log": "TextLog"}
    for entity, archetype in expected.items():
        assert archetype in found.get(entity, set()), (entity, found.get(entity))
    for entity in ("/body/mesh", "/terrain"):
        names = {n for c in RrdReader(str(rrd)).stream() if c.entity_path == entity
                 for n in c.to_record_batch().schema.names}
        assert "Mesh3D:vertex_normals" in names, entity  # shaded, not a flat silhouette


def test_a_screenshot_of_the_replay_shows_the_body_in_its_squeeze_colours(replayed, tmp_path):
    """The viewer, headless, draws the replay: the 3-D view holds pixels of the squeeze's
    colour scale (viridis, yellow at full squeeze) where the body is. Needs a Vulkan
    device (lavapipe in CI)."""
    from PIL import Image

    from wormfield.logs.live import ViewerError, screenshot

    run, _, _ = replayed
    png = tmp_path / "shot.png"
    try:
        screenshot(run, str(png))
    except ViewerError as e:
        pytest.skip(f"no headless rerun viewer here: {e}")
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    h, w, _ = img.shape
    view = img[int(0.05 * h):int(0.5 * h), :int(0.6 * w)]  # the body's view: top left
    yellow = (view[..., 0] > 200) & (view[..., 1] > 190) & (view[..., 2] < 90)  # viridis' top end
    purple = (view[..., 0] > 50) & (view[..., 0] < 90) & (view[..., 1] < 40) & (view[..., 2] > 70)  # its bottom
    assert yellow.sum() > 200 and purple.sum() > 200, (yellow.sum(), purple.sum())


def test_the_heading_and_roll_plot_is_not_scaled_onto_rounding():
    """A straight run's heading and roll of 1e-11 rad show as flat lines on at least
    +-10 deg; a turn of 90 deg fits in the plot with a margin; a roll NaN in an old file
    is left out."""
    import math
    from types import SimpleNamespace

    from wormfield.logs.reader import RunFile
    from wormfield.logs.replay import ANGLE_SPAN_DEG, angle_range

    def run(headings, rolls):
        rows = [(k, SimpleNamespace(heading=h, roll=r)) for k, (h, r) in enumerate(zip(headings, rolls))]
        return RunFile(path="x.mcap", messages={"/metrics": rows})

    lo, hi = angle_range([run([0.0, 1e-11, -1e-11], [1e-11, 0.0, 2e-11])])
    assert lo <= -ANGLE_SPAN_DEG and hi >= ANGLE_SPAN_DEG and hi - lo < 2.5 * ANGLE_SPAN_DEG
    lo, hi = angle_range([run([0.0, math.pi / 4, math.pi / 2], [math.nan] * 3)])
    assert hi > 90.0 and lo < -ANGLE_SPAN_DEG and math.isfinite(lo)
