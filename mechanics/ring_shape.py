"""Each ring held to its actuated shape by shape matching (Mueller et al. 2005), the body
solver's ``"shape"`` stage.

Why: one relaxed Jacobi pass a substep gives a soft spring at most the stiffness
omega m / (2 dt^2), so a ring made of springs is only as round as the substep is short
(mechanics/CALIBRATION.md, "Round sections"). A ring matched as a unit has the stiffness
its parameter gives at any substep: each substep, per worm and ring,

1. the goal: the ring's rest shape at this substep's activations, node j at radius
   rho_j R, rho_j = 1 - squeeze_max * a_j (a_j the circumferential activation at the
   node's angle, as the ring springs take theirs), centred on its mass-weighted centroid;
2. the best rotation of the goal onto the ring as it stands: the ring's plane from its
   area vector (the nodes' cross products around it), then the angle in that plane that
   maximises sum m_j P_j . R q_j (two sums, no iteration: the planar Procrustes problem);
3. every node moved by the same share ``s`` of the way from its in-plane offset to its
   goal, out-of-plane offsets left to the other springs. ``s = kappa dt^2 / (1 + kappa
   dt^2)`` is an implicit (backward Euler) step of a spring of stiffness kappa per kg of
   the node's mass toward the goal, so the ring's stiffness is kappa whatever dt;
4. the nodes on the ground left to the contact: in steps 1 to 3 a node weighs its mass
   times the share of it that did not touch the ground at the last substep
   (``Body.contact_share``: 0 in the air, 1 at a node touching, the two nodes' shares of
   an arc's touch between), and it moves by that share of its correction. Matched with
   the rest, a touching node's correction was a slip that the contact's friction then
   took back, so the others kept a push the ground paid for: the prescribed crawl's
   loaded rings crept forward at 1.1 mm/s (the Jacobi body: 0.5) and it ran 2.6 %
   faster than eq. 3 from the strain it stands on; left to the contact, 0.5 mm/s and
   0.3 % (mechanics/CALIBRATION.md, "The solver").

One ``s`` for the whole ring, the weighted centroid and the optimal angle make the
corrections sum to zero momentum and zero torque about the ring's normal: a matched ring
neither drifts nor spins itself (the mirror and momentum tests in tests/physics hold it).

The actuators' work through the goal (``match``'s return): the goal's radial motion of
the substep, delta_j = (rho_j now - rho_j before) R, against the spring's force on the
goal, m_j s / dt^2 (P_j - G_j), its positive part per ring (a motor takes none back).
"""

import numpy as np
import taichi as ti

from wormfield.device import FieldGroup


def ring_rest_offsets(geometry) -> np.ndarray:
    """(N, 2) m: each node's rest offset in its ring's plane from the ring's centre, along
    (+y, +z) at rest: R (cos theta, sin theta), theta from +y through +z, the order in
    which the ring's nodes run (counter-clockwise about +x, so the area vector points
    to the head)."""
    rings, n = geometry.grid
    x = geometry.rest_positions.reshape(rings, n, 3)
    centre = x.mean(axis=1, keepdims=True)
    return (x - centre)[..., 1:].reshape(-1, 2)


def shape_share(stiffness: float, dt: float) -> float:
    """The share of the way to its goal a node moves in one substep: backward Euler for a
    spring of ``stiffness`` per kg (1/s^2) over ``dt`` s."""
    k = stiffness * dt * dt
    return k / (1.0 + k)


@ti.data_oriented
class RingShape:
    """The rings' rest offsets and masses for ``body`` (a ``mechanics.body.Body`` whose
    nodes are rings: ``geometry.build``'s lattice)."""

    def __init__(self, body, mem: FieldGroup):
        g = body.geometry
        self.rings, self.n = g.grid
        self.rest_offset = mem.field(float, g.n_nodes, n=2, fill=ring_rest_offsets(g).astype(body.dtype))
        self.node_sector = mem.field(ti.i32, g.n_nodes, fill=g.node_sector.astype(np.int32))
        self.node_next = mem.field(ti.i32, g.n_nodes, fill=((g.node_sector + 1) % self.n).astype(np.int32))
        self.node_frac = mem.field(float, g.n_nodes, fill=g.node_sector_frac.astype(body.dtype))
        self.squeeze = g.params.squeeze_max
        self.stiffness = g.params.ring_shape_stiffness
        # for the body's dt (``set_dt``, once, as the springs' constants): the share s and
        # the spring's force per metre and kg, s / dt^2; read, not recomputed a substep,
        # so that every compilation of the stage (a batch's, a single worm's) uses the
        # same two numbers
        self.share = mem.field(float, ())
        self.force_per_m_kg = mem.field(float, ())

    @ti.func
    def set_dt(self, dt):
        k = self.stiffness * dt * dt
        self.share[None] = k / (1.0 + k)
        self.force_per_m_kg[None] = self.stiffness / (1.0 + k)

    @ti.func
    def _at_node(self, a: ti.template(), b, k, i):
        """Body-grid array ``a`` (batch, rings, sectors) at node i's angle on ring k."""
        f = self.node_frac[i]
        return (1.0 - f) * a[b, k, self.node_sector[i]] + f * a[b, k, self.node_next[i]]

    @ti.func
    def _weight(self, body: ti.template(), b, i):
        """Node i's weight in its ring's match: its mass times the share of it off the
        ground at the last substep (``contact_share``; the module's step 4)."""
        return body.mass[i] * (1.0 - body.contact_share[b, i])

    @ti.func
    def match(self, body: ti.template(), b, k):
        """Ring k of worm b one substep toward its actuated shape (the module's steps);
        returns the actuators' positive work through the goal, J."""
        n = ti.static(self.n)
        share, force = self.share[None], self.force_per_m_kg[None]
        first = k * n
        # the mass-weighted centroids of the ring and of its goal (rest offsets scaled)
        mass = 0.0
        c = ti.Vector([0.0, 0.0, 0.0])
        qc = ti.Vector([0.0, 0.0])
        for j in range(n):
            i = first + j
            m = self._weight(body, b, i)
            rho = 1.0 - self.squeeze * self._at_node(body.act_c, b, k, i)
            mass += m
            c += m * body.x[b, i]
            qc += (m * rho) * self.rest_offset[i]
        mass = ti.max(mass, 1e-12 * body.mass[first])  # a ring wholly on the ground: no match
        c /= mass
        qc /= mass
        # the ring's plane: its area vector, and an in-plane basis from the first node
        area = ti.Vector([0.0, 0.0, 0.0])
        for j in range(n):
            i = first + j
            area += (body.x[b, i] - c).cross(body.x[b, first + (j + 1) % n] - c)
        normal = area.normalized()
        r0 = body.x[b, first] - c
        u = (r0 - r0.dot(normal) * normal).normalized()
        v = normal.cross(u)
        # the best angle in the plane: maximise sum m P . R(phi) q
        dot, crs = 0.0, 0.0
        for j in range(n):
            i = first + j
            m = self._weight(body, b, i)
            rho = 1.0 - self.squeeze * self._at_node(body.act_c, b, k, i)
            q = rho * self.rest_offset[i] - qc
            r = body.x[b, i] - c
            pu, pv = r.dot(u), r.dot(v)
            dot += m * (pu * q[0] + pv * q[1])
            crs += m * (q[0] * pv - q[1] * pu)
        norm = ti.sqrt(dot * dot + crs * crs)
        cos_p, sin_p = 1.0, 0.0
        if norm > 1e-30:
            cos_p, sin_p = dot / norm, crs / norm
        work = ti.cast(0.0, ti.f64)
        for j in range(n):
            i = first + j
            rho = 1.0 - self.squeeze * self._at_node(body.act_c, b, k, i)
            q = rho * self.rest_offset[i] - qc
            gu, gv = cos_p * q[0] - sin_p * q[1], sin_p * q[0] + cos_p * q[1]
            goal = gu * u + gv * v
            r = body.x[b, i] - c
            inplane = r - r.dot(normal) * normal
            d = goal - inplane
            # the goal's radial motion this substep: rho fell by squeeze * d(activation)
            drho = -self.squeeze * self._at_node(body.dact_c, b, k, i)
            radial = goal.normalized() * (drho * self.rest_offset[i].norm())
            free = 1.0 - body.contact_share[b, i]
            work += ti.cast((body.mass[i] * free * force) * d.dot(radial), ti.f64)
            body.x[b, i] = body.x[b, i] + (share * free) * d
        return ti.max(work, ti.cast(0.0, ti.f64))

