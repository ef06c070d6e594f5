"""Parameters of the braided-mesh body and its contact, all defaults in one place.

SI units: metres, kilograms, seconds, newtons. The body lies along +x with its head at
the larger x; around the body the angle starts at +y (the left side), turns through +z
(the top) to -y (the right side) and -z (the belly).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from wormfield.errors import ConfigError, InputError

# The body's largest substep: with one Gauss-Seidel pass per substep the lattice's
# stiffest constraints (the fibers) stretch by more than 1 % under full actuation beyond
# it; see tests/physics/test_body.py::test_fibers_hold_their_length_under_full_actuation.
DT_MAX = 2e-3  # s
END_CAP_CHORDS = ("quarter", "disc")
# The body's solvers (BodyParams.solver; mechanics/body.py) and the substep each keeps the
# calibrated body's shape at, the substep a config gets with its solver unless it gives
# one (mechanics/CALIBRATION.md, "The solver": ``python studies/body/compare_solvers.py``):
# - "jacobi" (the body was calibrated on it): the soft springs alone, ``soft_passes``
#   relaxed Jacobi passes a substep, Chebyshev-weighted with ``chebyshev_rho``. A pass
#   gives a soft spring the stiffness omega / (compliance + 2 w dt^2), w a node's inverse
#   mass, so the substep caps every soft spring's stiffness (450 N/m at 1 ms, 7,100 N/m
#   at 0.25 ms) and the rings are as round as the substep is short: 0.25 ms;
# - "shape": the same Jacobi pass, then every ring matched to its actuated shape
#   (mechanics/ring_shape.py), which holds the rings round at any substep: 1 ms, 3.6
#   times the body's speed, and a crawl that differs from the calibrated one (its
#   loaded rings creep at 1 ms, as Jacobi's do there; it turns a third less under an
#   uneven squeeze: CALIBRATION.md, "The solver");
# - "gauss_seidel": the soft springs swept in their order and in its mirror image and
#   averaged, as the fibers are, over-relaxed by ``sor_omega`` (the fused schedule only;
#   a study): 1 ms;
# - "xpbd" (the default): the calibrated body solved toward backward Euler, to run it at
#   1 ms: each soft spring given the stiffness one "jacobi" pass gives it at that
#   solver's substep, omega / (compliance + w dt^2), as a compliance of its own, then
#   ``soft_passes`` (3) Gauss-Seidel sweeps over them and the fibers (at the fibers' own
#   compliance) that carry each spring's multiplier from sweep to sweep (XPBD, Macklin et
#   al. 2016), the positions restarted half-way through them from the predicted ones and
#   the multipliers (backward Euler's primal equation), which brings the soft springs to
#   their implicit step; swept in colours closed under the mirror
#   (mechanics/sweep_order.py), so one sweep is its own mirror image: 1 ms. The fibers in
#   the same sweeps, not after them, keep the field's turn (CALIBRATION.md, "One solve
#   for the soft springs and the fibers").
SOLVERS = ("jacobi", "shape", "gauss_seidel", "xpbd")
SOLVER_SUBSTEP = {"jacobi": 2.5e-4, "shape": 1e-3, "gauss_seidel": 1e-3, "xpbd": 1e-3}  # s
# the soft springs' passes or sweeps a config gets with its solver unless it gives
# body.soft_passes: "xpbd", 3, the fewest that keep the crawl's figures (two let the loaded
# rings creep; three run the body alone at 1.12 to 1.13 times the substeps a second of four,
# within a percent of its figures, and climb 25 degrees 2 to 3 % slower:
# mechanics/CALIBRATION.md, "A whole-body solve at 1 ms"); the others, 1
SOLVER_PASSES = {"jacobi": 1, "shape": 1, "gauss_seidel": 1, "xpbd": 3}
SERIAL_SOLVERS = ("gauss_seidel",)  # a sweep in series over every soft spring: the fused schedule only
# the most soft passes a substep: the Jacobi passes are unrolled when the kernels compile
# (each with its Chebyshev weight), the sweeps are a loop
SOFT_PASSES_MAX = {"jacobi": 8, "shape": 8, "gauss_seidel": 64, "xpbd": 64}
DEFAULT_SOLVER = "xpbd"
# the ring bending springs' rest lengths under a squeeze that varies around a ring (the
# turn's weaker side): "circle", each the chord of its arc on the circle the ring's
# squeezed circumference closes on (the arc's own squeezed length around it), a shape
# the ring can take; "local", each scaled by the squeeze at its own angle, as if each
# stretch of the ring sat on a circle of its own radius, a shape that does not close
# when the squeeze varies as the cosine of the angle, and the ring's springs fight
# (mechanics/CALIBRATION.md, "The ring's bending rest shape under an uneven squeeze")
RING_BEND_RESTS = ("circle", "local")
SUBSTEP = SOLVER_SUBSTEP[DEFAULT_SOLVER]  # s, the default solver's: the default run's substep

# The soft body, for comparison: the same mesh with the ring and bending compliances that
# 1 ms allows, no end caps, contact at the nodes only and its mass shared equally, at
# 1 ms. Its squeezed rings sag into ovals under its weight and it rolls by itself
# (mechanics/CALIBRATION.md); the probe scripts' ``--soft`` runs it.
SOFT_BODY = dict(solver="jacobi", ring_compliance=1e-3, ring_bending_compliance=2e-4, fiber_bending_compliance=5e-5,
                 end_caps=False, arc_contact=False, payload_share=0.0)
SOFT_SUBSTEP = 1e-3  # s


@dataclass(frozen=True)
class BodyParams:
    # --- geometry (the robot line of model.md: 0.6-0.75 m long, radius 0.08-0.16 m) ---
    length: float = 0.7  # rest length of the tube, m
    radius: float = 0.1  # rest radius, m
    strands: int = 12  # helical strands per direction = nodes per ring = sectors around
    rings: int = 28  # rings of fiber crossings from head to tail (braid angle 45 deg at rest)
    mass: float = 1.2  # total mass, kg
    # the share of the mass carried along the belly (a robot's battery, electronics and
    # motors below its axis), on each ring's lower nodes in proportion to their depth
    # below the axis at rest; the rest shared equally by all nodes. 0: a uniform tube,
    # which a round section leaves without any roll stiffness (mechanics/CALIBRATION.md,
    # "Roll under the turn"); 0.5 puts the centre of mass 3.9 cm below the axis
    payload_share: float = 0.5
    node_radius: float = 0.005  # contact radius of a node (the mesh's thickness), m

    # --- materials, as XPBD compliances (1 / stiffness); ~0 = inextensible ---
    fiber_compliance: float = 1e-7  # helical fiber segments, m/N
    fiber_bending_compliance: float = 5e-6  # springs over two fiber segments, m/N
    ring_compliance: float = 2e-4  # circumferential actuators, m/N
    ring_bending_compliance: float = 2e-5  # springs over two ring segments (roundness), m/N
    longitudinal_compliance: float = 2e-2  # longitudinal return springs / actuators, m/N
    jacobi_omega: float = 0.25  # relaxation of the Jacobi pass over the soft springs
    # Jacobi passes (or Gauss-Seidel sweeps) over the soft springs per substep; None: the
    # solver's (SOLVER_PASSES)
    soft_passes: int | None = None
    # with soft_passes > 1: the passes combined by Chebyshev's weights (Wang 2015) for this
    # estimate of the Jacobi iteration's spectral radius, in [0, 1); 0: plain passes
    chebyshev_rho: float = 0.0
    sor_omega: float = 1.0  # "gauss_seidel": over-relaxation of each projection, in (0, 2)
    solver: str = DEFAULT_SOLVER  # SOLVERS; each runs at its own substep (SOLVER_SUBSTEP)
    # "shape": the rings' stiffness toward their actuated shape per kg of node mass, 1/s^2
    # (a ring mode's frequency sqrt(kappa) / 2 pi; mechanics/ring_shape.py)
    ring_shape_stiffness: float = 2e6
    fiber_passes: int = 2  # Gauss-Seidel passes over the fibers per substep (the others: 1)
    damping: float = 20.0  # relative velocity damping along every spring, 1/s
    drag: float = 2.0  # drag on every node's absolute velocity (air, material), 1/s

    # --- what keeps the end rings round and the contact smooth (mechanics/CALIBRATION.md) ---
    end_caps: bool = True  # chords across the end rings (the robot's end caps)
    # "disc": chords over a quarter to just under half a turn, a stiff cap that holds the
    # end rings at their rest width while they carry the body's ends; "quarter": over a
    # quarter turn alone, 1 % wider end rings (mechanics/CALIBRATION.md, "End caps, one
    # touch a ring, the actuators' lag")
    end_cap_chords: str = "disc"
    end_cap_compliance: float = 2e-5  # the caps' chords, m/N (as the rings' bending)
    arc_contact: bool = True  # the rings touch the ground on their arcs, not only at the nodes

    # --- actuation: activation 1 shortens the rest length by these fractions ---
    # s, first-order lag of the actuators behind their commands; a faster one slips less
    # but climbs slower, and turned less sharply under the squeeze over the whole body
    # (mechanics/CALIBRATION.md, "End caps, one touch a ring, the actuators' lag")
    actuator_tau: float = 0.05
    squeeze_max: float = 0.45  # circumferential actuators (ring chord)
    ring_bend_rest: str = "circle"  # RING_BEND_RESTS
    contract_max: float = 0.3  # longitudinal actuators

    def __post_init__(self) -> None:
        for name in ("length", "radius", "mass", "node_radius", "fiber_compliance",
                     "fiber_bending_compliance", "ring_compliance", "ring_bending_compliance",
                     "longitudinal_compliance", "end_cap_compliance", "actuator_tau", "ring_shape_stiffness"):
            v = getattr(self, name)
            if not _finite(v) or v <= 0:
                raise ConfigError(f"body.{name} = {v!r}: must be a number > 0")
        for name in ("damping", "drag"):
            if not _finite(getattr(self, name)) or getattr(self, name) < 0:
                raise ConfigError(f"body.{name} = {getattr(self, name)!r}: must be a number >= 0")
        if not isinstance(self.strands, int) or self.strands < 6 or self.strands % 2:
            raise ConfigError(f"body.strands = {self.strands!r}: must be an even integer >= 6")
        if not isinstance(self.rings, int) or self.rings < 8:
            raise ConfigError(f"body.rings = {self.rings!r}: must be an integer >= 8")
        if not _finite(self.jacobi_omega) or not 0 < self.jacobi_omega <= 2:
            raise ConfigError(f"body.jacobi_omega = {self.jacobi_omega!r}: must be in (0, 2]")
        if not _finite(self.payload_share) or not 0 <= self.payload_share < 1:
            raise ConfigError(f"body.payload_share = {self.payload_share!r}: must be in [0, 1)")
        for name in ("end_caps", "arc_contact"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"body.{name} = {getattr(self, name)!r}: must be true or false")
        if self.end_cap_chords not in END_CAP_CHORDS:
            raise ConfigError(f"body.end_cap_chords = {self.end_cap_chords!r}: must be one of "
                             f"{', '.join(map(repr, END_CAP_CHORDS))}")
        if self.ring_bend_rest not in RING_BEND_RESTS:
            raise ConfigError(f"body.ring_bend_rest = {self.ring_bend_rest!r}: must be one of "
                              f"{', '.join(map(repr, RING_BEND_RESTS))}")
        if self.solver not in SOLVERS:
            raise ConfigError(f"body.solver = {self.solver!r}: must be one of {', '.join(map(repr, SOLVERS))}")
        if self.soft_passes is None:  # the solver's own count, as a config without the key gets
            object.__setattr__(self, "soft_passes", SOLVER_PASSES[self.solver])
        most = SOFT_PASSES_MAX[self.solver]
        if not isinstance(self.soft_passes, int) or isinstance(self.soft_passes, bool) or not 1 <= self.soft_passes <= most:
            raise ConfigError(f"body.soft_passes = {self.soft_passes!r}: must be an integer in [1, {most}] "
                              f"with body.solver = {self.solver!r}")
        if not _finite(self.chebyshev_rho) or not 0.0 <= self.chebyshev_rho < 1.0:
            raise ConfigError(f"body.chebyshev_rho = {self.chebyshev_rho!r}: must be a number in [0, 1)")
        if not _finite(self.sor_omega) or not 0.0 < self.sor_omega < 2.0:
            raise ConfigError(f"body.sor_omega = {self.sor_omega!r}: must be a number in (0, 2)")
        if not isinstance(self.fiber_passes, int) or not 1 <= self.fiber_passes <= 8:
            raise ConfigError(f"body.fiber_passes = {self.fiber_passes!r}: must be an integer in [1, 8]")
        for name in ("squeeze_max", "contract_max"):
            v = getattr(self, name)
            if not _finite(v) or not 0 <= v < 0.9:
                raise ConfigError(f"body.{name} = {v!r}: must be in [0, 0.9)")

    @property
    def ring_spacing(self) -> float:
        """Axial distance between consecutive rings at rest, m."""
        return self.length / (self.rings - 1)

    @property
    def braid_angle_deg(self) -> float:
        """Angle between the fibers and the body axis at rest, degrees."""
        chord = 2 * self.radius * math.sin(math.pi / (2 * self.strands))
        return math.degrees(math.atan2(chord, self.ring_spacing))

    @classmethod
    def from_braid_angle(cls, braid_angle_deg: float, **kw) -> "BodyParams":
        """Parameters whose ring count gives (about) this braid angle, in (0, 90) degrees."""
        if not _finite(braid_angle_deg) or not 0 < braid_angle_deg < 90:
            raise InputError(f"braid_angle_deg = {braid_angle_deg!r}: must be in (0, 90) degrees")
        base = cls(**kw)
        chord = 2 * base.radius * math.sin(math.pi / (2 * base.strands))
        spacing = chord / math.tan(math.radians(braid_angle_deg))
        return dataclasses.replace(base, rings=max(8, int(round(base.length / spacing)) + 1))

    def replace(self, **changes) -> "BodyParams":
        """A copy with these fields changed; a new solver brings its own passes unless
        they are given or were set apart from the old solver's."""
        if ("solver" in changes and "soft_passes" not in changes
                and self.soft_passes == SOLVER_PASSES[self.solver]):
            changes["soft_passes"] = None
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class ContactParams:
    mu_static: float = 0.8  # Coulomb static coefficient
    mu_kinetic: float = 0.6  # Coulomb kinetic coefficient (<= static)
    # anisotropy in the body frame: multipliers of mu for slip forward (toward the head),
    # backward and sideways; 1 : 1 : 1 is isotropic
    forward: float = 1.0
    backward: float = 1.0
    sideways: float = 1.0

    def __post_init__(self) -> None:
        for name in ("mu_static", "mu_kinetic", "forward", "backward", "sideways"):
            v = getattr(self, name)
            if not _finite(v) or v < 0:
                raise ConfigError(f"contact.{name} = {v!r}: must be a number >= 0")
        if self.mu_kinetic > self.mu_static:
            raise ConfigError(f"contact.mu_kinetic = {self.mu_kinetic}: must be <= mu_static "
                             f"= {self.mu_static}")


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
