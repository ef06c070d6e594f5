"""A run's measures: ``Metrics`` accumulates one worm's records into its summary, and
the suite's judgement of a run (rolled over, stuck, the goal reached, success) lives
here beside it, so that the command line, the suite and a user's own script judge alike.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from wormfield.fields.analysis import wave_stats
from wormfield.mechanics import observe, theory

from .records import RecentRows, ThinnedRows

if TYPE_CHECKING:  # for the annotations only: simulation imports this module
    from .simulation import Observation, Simulation

SLIP_WINDOW = 100  # records over which the running slip is measured
SLIP_EVERY = 10  # records between updates of the running slip (its search is costly)


class Metrics:
    """Accumulates records into one worm's summary numbers.

    Memory is fixed when a run starts (``wormfield/records.py``): the last
    ``KYMOGRAPH_RECORDS`` records (300 s at the default record rate) are kept whole, with
    the strain and squeeze kymographs that the wave speed and the slip need (the
    summary's wave speed and slip are over that window, the whole run when it is
    shorter); the whole run's trajectory (time, centre of mass) in at most
    ``TRAJECTORY_RECORDS`` evenly spaced rows; and the first record.
    Cost of transport: the actuators' positive work (``Body.actuator_work``) over the
    weight times the distance travelled.

    The public names: ``add(obs)`` takes worm ``worm``'s record of an ``Observation`` and
    returns its row (t s, com (3,) m, heading and roll rad, speed m/s over the last two
    records, body_length m, slip over the last records); ``summary()`` the run's
    numbers, each key with its unit in its name (``speed_body_lengths_per_min``,
    ``heading_change_deg``, ...); ``trajectory()``, ``trajectory_times()``,
    ``tail_path()``, ``heading_path()`` the path (m, s, m, rad); ``wave_speed()`` m/s,
    ``slip()``, ``forward_distance()`` m over a window of the last records;
    ``turning_radius()`` body lengths; ``cost_of_transport()``; ``count`` the records
    added, ``initial_heading`` rad. The rest is the class's own."""

    KYMOGRAPH_RECORDS = 3000
    TRAJECTORY_RECORDS = 4096
    # the columns of a record's row
    T, COM, HEADING, LENGTH, WORK, ROLL, PITCH = 0, slice(1, 4), 4, 5, 6, 7, 8
    COLUMNS = 9
    ROLLED_OVER = math.pi / 2  # rad: past this the body lies on its back or side beyond
    STRAIGHT_DEG = 5.0  # a heading change below this is no turn: its radius is nan

    def __init__(self, sim: Simulation, worm: int = 0):
        from .simulation import check_worm

        check_worm(worm, sim.batch)
        self.worm = worm
        self._weight = sim.body.total_mass * sim.cfg.world.gravity  # N, for the cost of transport
        self._g = sim.geometry
        s = sim.cfg.simulation
        records = int(round(s.duration / s.control_dt)) // sim.cfg.log.every + 2  # the run's, at most
        keep = min(self.KYMOGRAPH_RECORDS, records)
        self._recent = RecentRows(keep, self.COLUMNS)
        self._strain = RecentRows(keep, sim.geometry.grid[0] - 1)  # the sections' strain along the body
        self._squeeze = RecentRows(keep, sim.geometry.grid[0])
        # t, centre of mass (x, y, z), the tail ring's centre (x, y), the heading (unwrapped)
        self._path = ThinnedRows(min(self.TRAJECTORY_RECORDS, max(records, 2)), 7)
        self._first = None  # the first record's row
        self._record_dt = float("nan")  # s between the first two records
        self._running_slip = float("nan")  # over the last SLIP_WINDOW records, every SLIP_EVERY
        self._largest_roll = 0.0  # rad, the largest |roll| of any record
        self._largest_pitch = 0.0  # rad, the largest |pitch| of any record, from the first
        self._rolled_over_at = float("nan")  # s, the first record with |roll| past ROLLED_OVER (nan: none)

    def trajectory(self) -> np.ndarray:
        """(rows, 3) centre of mass, m, over the whole run: every record, or when the run
        had more than ``TRAJECTORY_RECORDS``, evenly spaced ones and the last."""
        return self._path.rows()[:, 1:4]

    def trajectory_times(self) -> np.ndarray:
        """The times of ``trajectory``'s rows, s."""
        return self._path.rows()[:, 0]

    def tail_path(self) -> np.ndarray:
        """(rows, 2) the tail ring's centre (x, y), m, at ``trajectory``'s times."""
        return self._path.rows()[:, 4:6]

    def heading_path(self) -> np.ndarray:
        """(rows,) the heading, rad, unwrapped (a turn past a full circle goes on
        counting), at ``trajectory``'s times."""
        return self._path.rows()[:, 6]

    @property
    def count(self) -> int:
        """Records added."""
        return self._recent.count

    @property
    def initial_heading(self) -> float:
        """The first record's heading, rad (the axis tail -> head from +x, left +)."""
        return float(self._first[self.HEADING])

    def add(self, obs: Observation) -> dict:
        """Take worm ``worm``'s part of the record ``obs``; its row (above)."""
        from .simulation import Observation

        if not isinstance(obs, Observation):
            raise TypeError(f"obs = {type(obs).__name__}: must be an Observation (sim.observe())")
        w = self.worm
        x = obs.positions[w:w + 1]
        com = observe.centre_of_mass(x, self._g.node_mass)[0]
        head = float(observe.heading(self._g, x)[0])
        roll = float(observe.roll(self._g, x)[0])
        centres = observe.ring_centres(self._g, x)[0]
        axis = centres[0] - centres[-1]  # tail -> head
        pitch = math.atan2(axis[2], math.hypot(axis[0], axis[1]))  # + nose up
        if self.count:  # unwrap both angles: a turn or a roll may pass a full circle
            last = self._recent.row(-1)
            head = last[self.HEADING] + math.remainder(head - last[self.HEADING], 2 * math.pi)
            roll = last[self.ROLL] + math.remainder(roll - last[self.ROLL], 2 * math.pi)
        self._largest_roll = max(self._largest_roll, abs(roll))
        if self._first is not None:  # from as it started (on a slope: the slope's)
            self._largest_pitch = max(self._largest_pitch, abs(pitch - self._first[self.PITCH]))
        if abs(roll) > self.ROLLED_OVER and math.isnan(self._rolled_over_at):
            self._rolled_over_at = obs.t
        row = np.array([obs.t, *com, head, observe.body_length(self._g, x)[0], obs.work[w], roll, pitch], float)
        if self._first is None:
            self._first = row
        elif self.count == 1:
            self._record_dt = row[self.T] - self._first[self.T]
        self._recent.add(row)
        self._path.add(np.array([*row[:4], *centres[-1, :2], head]))
        self._strain.add(observe.section_strain(self._g, x)[0])
        self._squeeze.add(obs.act_c[w].mean(axis=1))
        speed = 0.0
        if self.count > 1:
            prev = self._recent.row(-2)
            dt = row[self.T] - prev[self.T]
            speed = float(np.linalg.norm((row[self.COM] - prev[self.COM])[:2]) / dt) if dt > 0 else 0.0
        if self.count % SLIP_EVERY == 0:
            self._running_slip = self.slip(window=SLIP_WINDOW)
        return dict(t=obs.t, com=com, heading=head, roll=roll, speed=speed, body_length=row[self.LENGTH],
                    slip=self._running_slip)

    def _window(self, window: int | None) -> int:
        """Records a measurement spans: the last ``window``, at most those kept."""
        return min(window or len(self._recent), len(self._recent))

    def wave_speed(self, window: int | None = None) -> float:
        """Speed of the squeeze wave along the undeformed body, m/s (+ toward the tail),
        measured from the activation kymograph of the last ``window`` records (default:
        all those kept)."""
        n = self._window(window)
        if n < 8:
            return float("nan")
        st = wave_stats(self._squeeze.last(n), self._record_dt, margin=0.05)
        if st.amplitude < 0.1:
            return 0.0
        return st.phase_velocity * self._g.params.ring_spacing

    def slip(self, window: int | None = None) -> float:
        """1 - distance / the theory's no-slip distance, over the last ``window`` records
        (default: all those kept): the theory's speed is the measured wave speed times the
        sections' mean strain along the body (``observe.section_strain``, eq. 3's). Negative
        where sections slide forward while they carry weight, as the neural crawl's end
        rings do (mechanics/CALIBRATION.md, "The crawl against eq. 3")."""
        n = self._window(window)
        if n < 8:
            return float("nan")
        V = self.wave_speed(n)
        predicted = theory.predicted_speed(self._strain.last(n), abs(V))
        actual = self.forward_distance(n) / (self._recent.row(-1)[self.T] - self._recent.row(-n)[self.T])
        return theory.slip(actual, predicted) if predicted > 1e-9 else float("nan")

    def forward_distance(self, window: int | None = None) -> float:
        """Distance of the centre of mass along the heading at the start (of the run, or of
        the last ``window`` records, at most those kept), m."""
        start = self._recent.row(-self._window(window)) if window else self._first
        h0 = start[self.HEADING]
        d = (self._recent.row(-1)[self.COM] - start[self.COM])[:2]
        return float(d[0] * math.cos(h0) + d[1] * math.sin(h0))

    def _travel(self) -> float:
        """Straight-line distance of the centre of mass from the first record to the last, m."""
        return float(np.linalg.norm((self._recent.row(-1)[self.COM] - self._first[self.COM])[:2])) if self.count else 0.0

    def _change(self, column: int) -> float:
        """Last record's value less the first's."""
        return float(self._recent.row(-1)[column] - self._first[column]) if self.count else 0.0

    def summary(self) -> dict:
        n = self.count
        duration = self._change(self.T)
        dist = self._travel()
        L = self._g.params.length
        forward = self.forward_distance() if n else 0.0
        return dict(
            simulated_s=duration,
            distance_m=dist,
            forward_m=forward,
            speed_body_lengths_per_min=(dist / L) / duration * 60 if duration > 0 else 0.0,
            # along the heading at the start, signed (backward or sliding back: negative)
            forward_speed_m_s=forward / duration if duration > 0 else 0.0,
            forward_speed_bl_min=forward / L / duration * 60 if duration > 0 else 0.0,
            heading_change_deg=math.degrees(self._change(self.HEADING)),
            turning_radius_bl=self.turning_radius() / L,
            wave_speed_m_s=self.wave_speed(),
            slip=self.slip(),
            actuator_work_j=self._change(self.WORK),
            mean_power_w=self._change(self.WORK) / duration if duration > 0 else float("nan"),
            cost_of_transport=self.cost_of_transport(),
            # roll about the body's axis from as built (+: right-handed about tail -> head)
            roll_deg=math.degrees(self._recent.row(-1)[self.ROLL]) if n else 0.0,
            largest_roll_deg=math.degrees(self._largest_roll),
            largest_pitch_deg=math.degrees(self._largest_pitch),
            rolled_over_at_s=None if math.isnan(self._rolled_over_at) else self._rolled_over_at,  # None: never
        )

    def turning_radius(self) -> float:
        """The path of the centre of mass over the heading's change, m (its mean radius of
        curvature); nan when the heading changed by less than ``STRAIGHT_DEG``."""
        turn = self._change(self.HEADING)
        if abs(math.degrees(turn)) < self.STRAIGHT_DEG:
            return float("nan")
        xy = self.trajectory()[:, :2]
        return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) / abs(turn)

    def cost_of_transport(self) -> float:
        """The actuators' positive work over weight times distance (dimensionless; nan
        when the worm moved less than a millimetre, or weighs nothing: world.gravity = 0)."""
        dist = self._travel()
        if dist < 1e-3 or self._weight <= 0:
            return float("nan")
        return self._change(self.WORK) / (self._weight * dist)


RULES = ("past", "forward", "heading")


def judge(metrics: Metrics, rule: dict) -> dict:
    """A run against a scenario's success rule (a dict, ``experiments/bench.py``'s
    ``rule_of``): ``{"kind": "past", "path": [[x, y], ...], "distance_m": d}``, the whole
    body past a feature: the tail ring's centre, projected onto the nearest point of the
    polyline ``path`` (the course through the feature, a channel's centreline), d or more
    along it from its first vertex; ``{"kind": "forward", "distance_m": d}``, the tail
    ring's centre d along the initial heading; ``{"kind": "heading", "heading_deg": a}``, the heading
    changed by a (signed: + to the left) or more the same way; each ``within_s``
    simulated seconds (default: the run's length). Returns ``passed`` (within the time),
    ``time_to_pass_s`` (the first record that met it, counted from the first record;
    nan: never) and ``margin`` (at the end of the run, how far beyond the rule's line,
    distance or angle it was, negative when short; in ``margin_unit``, m or deg)."""
    return judge_path(metrics.trajectory_times(), metrics.tail_path(), metrics.heading_path(), rule)


def judge_path(times: np.ndarray, tail: np.ndarray, heading: np.ndarray, rule: dict) -> dict:
    """``judge`` on a run's path: record times (s), the tail ring's centre (rows, 2) m
    and the unwrapped heading (rad) at those times."""
    kind = rule["kind"]
    if kind == "past":
        progress, unit = along_path(np.asarray(rule["path"], float), tail) - rule["distance_m"], "m"
    elif kind == "forward":
        h0 = heading[0]
        progress = (tail - tail[0]) @ np.array([math.cos(h0), math.sin(h0)]) - rule["distance_m"]
        unit = "m"
    elif kind == "heading":
        sign = math.copysign(1.0, rule["heading_deg"])
        progress = sign * np.degrees(heading - heading[0]) - abs(rule["heading_deg"])
        unit = "deg"
    else:
        raise ValueError(f"rule kind = {kind!r}: must be one of {', '.join(RULES)}")
    met = progress >= 0
    t = float(times[np.argmax(met)] - times[0]) if met.any() else float("nan")
    within = rule.get("within_s", math.inf)
    return dict(passed=bool(not math.isnan(t) and t <= within), time_to_pass_s=t,
                margin=float(progress[-1]), margin_unit=unit)


def along_path(path: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(rows,) m: how far along the polyline ``path`` (K, 2) from its first vertex the
    nearest point of it to each of ``points`` (rows, 2) lies."""
    a, b = path[:-1], path[1:]
    seg = b - a
    length = np.linalg.norm(seg, axis=1)
    start = np.concatenate([[0.0], np.cumsum(length)[:-1]])
    rel = points[:, None, :] - a[None]  # (rows, segments, 2)
    t = np.clip((rel * seg[None]).sum(-1) / np.maximum(length ** 2, 1e-30)[None], 0.0, 1.0)
    gap = np.linalg.norm(rel - t[..., None] * seg[None], axis=-1)
    nearest = np.argmin(gap, axis=1)
    rows = np.arange(len(points))
    return start[nearest] + t[rows, nearest] * length[nearest]


def rolled_over(positions: np.ndarray, rings: int, sectors: int) -> bool:
    """Whether a worm's body (positions (N, 3) m, ring by ring, each ring in increasing
    angle from +y through +z) lies upside down: its top sectors at rest (+z) now lower on
    average than its bottom ones."""
    x = np.asarray(positions).reshape(rings, sectors, 3)
    top, bottom = sectors // 4, 3 * sectors // 4  # the sectors at +z and -z at rest
    return bool(x[:, top, 2].mean() < x[:, bottom, 2].mean())


def stuck(forward_m: float, body_length: float) -> bool:
    """Whether a run got less than a tenth of a body length forward."""
    return not forward_m > 0.1 * body_length


def succeeded(stable: bool, flipped: bool, passed: bool) -> bool:
    """The suite's success: stable, not rolled over, and the scenario's rule met in its
    time (``judge``)."""
    return bool(stable and not flipped and passed)
