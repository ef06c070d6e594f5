"""The braided-mesh tube as a lattice (NumPy, built once).

Two families of helical fibers cross at nodes that lie on ``rings`` rings of ``strands``
nodes each, every other ring turned by half a node spacing (a diamond lattice). Node
``(k, j)``, ring k from the head, index j around, sits at angle
``theta = 2 pi (j + (k mod 2) / 2) / strands``. From each node the "+" fiber runs to the
node of the next ring at ``theta + pi / strands``, the "-" fiber to the one at
``theta - pi / strands``. Node index ``k * strands + j``: ring by ring from the head,
each ring in increasing angle.

Springs (every one a distance constraint, see ``Spring`` kinds):
- FIBER: segment of a helical fiber between two crossings (nearly inextensible);
- FIBER_BEND: over two segments of one fiber (its bending stiffness: it keeps squeezed,
  thin sections lifted while wide ones carry the weight); its rest length follows the
  braid's shape at the commanded local radius, so it resists kinks and sagging, not the
  squeeze itself;
- RING: circumferential actuator between neighbours of one ring;
- RING_BEND: over two ring neighbours (roundness), rest length following the squeeze
  (``ring_bend_rest``: the chord of its arc on the squeezed ring's circle, or scaled by
  the squeeze at its own angle);
  with ``end_caps`` also chords across the two end rings, over a quarter turn or, as a
  disc, over a quarter to just under half a turn (``end_cap_chords``; their compliance
  ``end_cap_compliance``): the robot's end caps, which hold the mesh's ends round
  (without them an end ring, which no fiber bending spring spans, flattens under the
  pull of the longitudinal springs; mechanics/CALIBRATION.md, "End caps, one touch a
  ring, the actuators' lag");
- LONG: longitudinal return spring / actuator between (k, j) and (k + 2, j), straight
  along the body; its ring position k + 1.

An actuated spring takes its activation at its own angle around the body, between the
two sectors nearest it (``sector_of``, ``sector_frac``), and a node's contact counts the
same way; sector s is centred at 2 pi (s + 0.5) / strands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import BodyParams

FIBER, FIBER_BEND, RING, RING_BEND, LONG = range(5)
SOLVE_RANK = (4, 3, 2, 0, 1)  # position of each kind in the solve order (by kind index)


@dataclass(frozen=True)
class BodyGeometry:
    """Rest state of one worm. Shapes: N nodes, S springs."""

    params: BodyParams
    rest_positions: np.ndarray  # (N, 3) m, world frame, tail ring at x = 0, axis at z = radius
    node_mass: np.ndarray  # (N,) kg, each node's (BodyParams.payload_share: the belly's heavier)
    springs: np.ndarray  # (S, 2) int node indices
    kinds: np.ndarray  # (S,) int: FIBER, FIBER_BEND, RING, RING_BEND, LONG
    rest_lengths: np.ndarray  # (S,) m
    ring_of: np.ndarray  # (S,) int: the body-grid ring whose activation sets its rest length (-1: none)
    sector_of: np.ndarray  # (S,) int: the sector at or before its angle around the body (-1: none)
    sector_frac: np.ndarray  # (S,) float in [0, 1): how far on toward the next sector its angle lies
    node_sector: np.ndarray  # (N,) int: the sector at or before each node's angle
    node_sector_frac: np.ndarray  # (N,) float in [0, 1): ... how far on toward the next
    triangles: np.ndarray  # (T, 3) int, for drawing the surface
    fiber_mirror: np.ndarray  # (F,) int: for the k-th fiber of the solve order, the position of its mirror image (y -> -y)
    head_nodes: np.ndarray  # (h,) int: the nodes whose centre is the head (the body axis's front)
    tail_nodes: np.ndarray  # (h,) int: ... the tail
    cap_chords: np.ndarray  # (S,) bool: the end caps' chords (RING_BEND springs, BodyParams.end_cap_compliance)

    @property
    def n_nodes(self) -> int:
        return len(self.rest_positions)

    @property
    def n_springs(self) -> int:
        return len(self.springs)

    @property
    def grid(self) -> tuple[int, int]:
        """The body grid (rings, sectors) on which activations and strains live."""
        return self.params.rings, self.params.strands

    @property
    def mirror_nodes(self) -> np.ndarray:
        """(N,) int: each node's mirror image under y -> -y. Node (k, j) sits at angle
        2 pi (j + (k mod 2) / 2) / n from +y, its image at pi minus that: node
        (k, n/2 - j - k mod 2)."""
        n = self.params.strands
        k, j = np.arange(self.n_nodes) // n, np.arange(self.n_nodes) % n
        return k * n + (n // 2 - j - k % 2) % n


def ring_angles(p: BodyParams, k: int) -> np.ndarray:
    n = p.strands
    return 2 * math.pi * (np.arange(n) + 0.5 * (k % 2)) / n


def node_angles(p: BodyParams) -> np.ndarray:
    """(rings, strands) rad: each node's angle around the body at rest, from +y (the
    left side) through +z (the top); flattened, in the nodes' order."""
    return np.stack([ring_angles(p, k) for k in range(p.rings)])


def node_masses(p: BodyParams) -> np.ndarray:
    """(N,) kg: ``(1 - payload_share)`` of the mass shared equally, the payload on each
    ring's nodes below the axis in proportion to their depth, -sin(theta), so that it
    hangs as a mirror-symmetric keel and every ring carries the same."""
    depth = np.maximum(-np.sin(node_angles(p)), 0.0)  # (rings, strands)
    keel = depth / depth.sum(axis=1, keepdims=True) / p.rings
    return (p.mass * ((1 - p.payload_share) / depth.size + p.payload_share * keel)).ravel()


def build(p: BodyParams) -> BodyGeometry:
    n, R = p.strands, p.rings
    pos = np.empty((R * n, 3))
    for k in range(R):
        th = ring_angles(p, k)
        pos[k * n:(k + 1) * n, 0] = p.length - k * p.ring_spacing  # head (k = 0) at +x
        pos[k * n:(k + 1) * n, 1] = p.radius * np.cos(th)
        pos[k * n:(k + 1) * n, 2] = p.radius + p.node_radius + p.radius * np.sin(th)

    def plus(k, j):  # the node of ring k + 1 at theta + pi/n
        return (k + 1, j + (k % 2))

    def minus(k, j):  # ... at theta - pi/n
        return (k + 1, j - 1 + (k % 2))

    node = lambda kj: kj[0] * n + kj[1] % n
    # the end caps' chords: over a quarter turn, or as a disc over a quarter to just under
    # half a turn (BodyParams.end_cap_chords)
    cap_spans = [n // 4] if p.end_cap_chords == "quarter" else list(range(n // 4, n // 2))
    rows = []  # (a, b, kind, ring, sector, 1 for an end cap's chord)
    for k in range(R):
        for j in range(n):
            a = node((k, j))
            if k + 1 < R:
                rows.append((a, node(plus(k, j)), FIBER, -1, -1, 0))
                rows.append((a, node(minus(k, j)), FIBER, -1, -1, 0))
            if k + 2 < R:
                rows.append((a, node(plus(*plus(k, j))), FIBER_BEND, k + 1, j, 0))
                rows.append((a, node(minus(*minus(k, j))), FIBER_BEND, k + 1, j, 0))
                rows.append((a, node((k + 2, j)), LONG, k + 1, j, 0))
            rows.append((a, node((k, j + 1)), RING, k, j, 0))
            rows.append((a, node((k, j + 2)), RING_BEND, k, (j + 1) % n, 0))
            if p.end_caps and k in (0, R - 1):  # the end caps (see the module's docstring)
                for span in cap_spans:
                    rows.append((a, node((k, j + span)), RING_BEND, k, j, 1))
    rows = np.array(rows, dtype=np.int64)
    theta = node_angles(p).ravel()
    actuated = rows[:, 4] >= 0  # a spring's angle: its ends' circular mean
    sector, spring_frac = _sector_position(np.angle(np.exp(1j * theta[rows[:, 0]]) + np.exp(1j * theta[rows[:, 1]])), n)
    rows[:, 4] = np.where(actuated, sector, -1)
    spring_frac = np.where(actuated, spring_frac, 0.0)
    node_sector, node_frac = _sector_position(theta, n)
    # Gauss-Seidel order: the softest springs first, the fibers last, so that after every
    # pass the nearly inextensible fibers are the constraints left satisfied.
    order = np.argsort(np.array(SOLVE_RANK)[rows[:, 2]], kind="stable")
    rows, spring_frac = rows[order], spring_frac[order]
    # the fibers (last) by colour (fiber_colours): the fibers of one colour share no node,
    # so the Gauss-Seidel sweep is the same one serial (the CPU's fused schedule) or
    # colour by colour in parallel (mechanics/body_wide.py)
    first = int(np.sum(rows[:, 2] != FIBER))
    by_colour = first + np.argsort(fiber_colours(rows[first:, :2], R * n), kind="stable")
    rows[first:], spring_frac[first:] = rows[by_colour], spring_frac[by_colour]
    springs = rows[:, :2]
    rest = np.linalg.norm(pos[springs[:, 0]] - pos[springs[:, 1]], axis=1)

    tris = _strip_triangles(pos, R, n)
    return BodyGeometry(params=p, rest_positions=pos, node_mass=node_masses(p),
                        springs=springs.astype(np.int32), kinds=rows[:, 2].astype(np.int32),
                        rest_lengths=rest, ring_of=rows[:, 3].astype(np.int32),
                        sector_of=rows[:, 4].astype(np.int32), sector_frac=spring_frac,
                        node_sector=node_sector, node_sector_frac=node_frac, triangles=tris,
                        fiber_mirror=_fiber_mirror(springs, rows[:, 2], n),
                        head_nodes=np.arange(n, dtype=np.int32),
                        tail_nodes=np.arange((R - 1) * n, R * n, dtype=np.int32), cap_chords=rows[:, 5] == 1)


def ring_arcs(g: BodyGeometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rings' arcs, for ``BodyParams.ring_bend_rest = "circle"``: (rings, strands)
    the ring spring from node (k, j) to (k, j + 1); per spring, the node j its arc
    starts at and how many ring springs it spans going on around (a ring bending spring
    or an end cap's chord, from its first end to its second; 0 for the other kinds)."""
    n = g.params.strands
    a, b = g.springs[:, 0].astype(np.int64), g.springs[:, 1].astype(np.int64)
    ring_seg = np.full((g.params.rings, n), -1, np.int32)
    ring = np.flatnonzero(g.kinds == RING)
    assert np.all(b[ring] == a[ring] // n * n + (a[ring] % n + 1) % n), "a ring spring joins (k, j) to (k, j + 1)"
    ring_seg[a[ring] // n, a[ring] % n] = ring
    assert np.all(ring_seg >= 0), "every ring has a spring a segment"
    bend = g.kinds == RING_BEND
    start = np.where(bend, a % n, 0).astype(np.int32)
    span = np.where(bend, (b % n - a % n) % n, 0).astype(np.int32)
    assert np.all(span[bend] >= 1) and np.all(2 * span[bend] < n), "a bending spring spans less than half a ring"
    return ring_seg, start, span


def fiber_colours(fibers: np.ndarray, n_nodes: int) -> np.ndarray:
    """A colour per fiber (``fibers`` (F, 2) node indices, in the solve order) such that
    no two fibers of a colour share a node: greedy in the solve order, each fiber the
    lowest colour its two nodes do not hold yet (on fibers already sorted by colour it
    gives the same colours). The braid's fibers join rings k and k + 1, four at a node:
    four colours."""
    used = [set() for _ in range(n_nodes)]
    colours = np.empty(len(fibers), np.int32)
    for c, (i, j) in enumerate(fibers):
        k = 0
        while k in used[i] or k in used[j]:
            k += 1
        colours[c] = k
        used[i].add(k)
        used[j].add(k)
    return colours


def _sector_position(theta: np.ndarray, n: int):
    """(sector at or before, fraction on toward the next) of angles ``theta``, sector s
    centred at 2 pi (s + 0.5) / n, the angle of the field's columns and of the commands
    (sensors/grid.py). Half the rings' nodes and ring springs, and the longitudinal and
    fiber bending springs of the others, lie half-way between two sectors: labelled
    with one of them (as in an earlier version) the squeeze pattern on those rings
    was turned half a sector one way, and the body turned left and right unequally."""
    pos = np.round(np.mod(theta * n / (2 * np.pi) - 0.5, n), 9)  # rounded: exact halves stay halves
    s0 = np.floor(pos)
    return (s0.astype(np.int32) % n), (pos - s0)


def _fiber_mirror(springs: np.ndarray, kinds: np.ndarray, n: int) -> np.ndarray:
    """For the fibers in solve order, the position among them of each one's mirror image:
    under y -> -y (theta -> pi - theta, left <-> right), which maps node (k, j) to
    (k, n / 2 - j - k mod 2) (n is even) and each fiber onto one of the other family. Not
    z -> -z (theta -> -theta), the mirror of an earlier version: its two sweeps both
    begin on the left side, and their average is not the mirror image of itself."""
    fibers = springs[kinds == FIBER]
    k, j = fibers // n, fibers % n
    mirrored = k * n + (n // 2 - j - (k % 2)) % n
    index = {tuple(sorted(f)): m for m, f in enumerate(fibers.tolist())}
    return np.array([index[tuple(sorted(f))] for f in mirrored.tolist()], dtype=np.int32)


def block(p: BodyParams, size: float = 0.1) -> BodyGeometry:
    """A rigid square test body of four nodes (stiff edges, softer diagonals), lying flat,
    head toward +x: the simple body of the friction tests. Mass ``p.mass``."""
    h = size / 2
    pos = np.array([[h, -h, 0], [h, h, 0], [-h, h, 0], [-h, -h, 0]], float)
    pos[:, 2] = p.node_radius
    springs = np.array([[0, 2], [1, 3], [0, 1], [1, 2], [2, 3], [3, 0]], np.int32)
    kinds = np.array([RING_BEND, RING_BEND, FIBER, FIBER, FIBER, FIBER], np.int32)
    zero = np.zeros(6, np.int32)
    return BodyGeometry(params=p, rest_positions=pos, node_mass=np.full(4, p.mass / 4), springs=springs, kinds=kinds,
                        rest_lengths=np.linalg.norm(pos[springs[:, 0]] - pos[springs[:, 1]], axis=1),
                        ring_of=zero, sector_of=zero, sector_frac=np.zeros(len(zero)),
                        node_sector=np.zeros(4, np.int32), node_sector_frac=np.zeros(4), triangles=np.array([[0, 1, 2], [0, 2, 3]], np.int32),
                        fiber_mirror=np.array([2, 1, 0, 3], np.int32),  # (y -> -y swaps edges 0-1.. as listed)
                        head_nodes=np.array([0, 1], np.int32), tail_nodes=np.array([2, 3], np.int32),
                        cap_chords=np.zeros(6, bool))


def placed(g: BodyGeometry, terrain, x: float = 0.0, y: float = 0.0, heading_deg: float = 0.0,
           lift: float = 0.0) -> np.ndarray:
    """Rest positions turned to ``heading_deg`` (about z), tilted onto the terrain's plane,
    moved so that the tail end sits at (x, y) and the lowest node touches the ground
    (plus ``lift``). Returns (N, 3) m."""
    pos = g.rest_positions.copy()
    pos[:, 0] -= pos[g.tail_nodes, 0].mean()
    c, s = math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))
    pos[:, :2] = pos[:, :2] @ np.array([[c, s], [-s, c]])
    n = np.array([-terrain.slope_x, -terrain.slope_y, 1.0])
    n /= np.linalg.norm(n)
    pos = pos @ _rotation_z_to(n).T
    pos[:, 0] += x
    pos[:, 1] += y
    clearance = pos[:, 2] - g.params.node_radius - terrain.height(pos[:, 0], pos[:, 1])
    pos[:, 2] -= clearance.min() - lift
    return pos


def _rotation_z_to(n: np.ndarray) -> np.ndarray:
    """The rotation taking +z to the unit vector n (Rodrigues)."""
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, n), float(np.dot(z, n))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _strip_triangles(pos, R, n) -> np.ndarray:
    """Triangles between consecutive rings: the staggered rings form a strip of triangles
    (each node of ring k, its neighbour j+1, and the node of ring k+1 between them),
    wound counter-clockwise seen from outside, so that their normals point out of the
    tube (drawing and shading)."""
    tris = []
    for k in range(R - 1):
        for j in range(n):
            a, b = k * n + j, k * n + (j + 1) % n
            # the node of ring k+1 between angles of a and b, and the one between b and the next
            c = (k + 1) * n + (j + (k % 2)) % n
            d = (k + 1) * n + (j + 1 + (k % 2)) % n
            tris.append((a, c, b))
            tris.append((b, c, d))
    return np.array(tris, dtype=np.int32)


def braid_length(p: BodyParams, radius: float) -> float:
    """Body length (head ring to tail ring) of the inextensible lattice at ``radius``: the
    discrete chord form of L^2 + (n pi D)^2 = b^2, per fiber segment
    ``dz^2 + (2 r sin(pi / 2n))^2 = b_seg^2``."""
    b_seg = math.hypot(p.ring_spacing, 2 * p.radius * math.sin(math.pi / (2 * p.strands)))
    chord = 2 * radius * math.sin(math.pi / (2 * p.strands))
    if chord >= b_seg:
        raise ValueError(f"radius = {radius}: the fibers cannot reach (fully opened braid)")
    return (p.rings - 1) * math.sqrt(b_seg ** 2 - chord ** 2)
