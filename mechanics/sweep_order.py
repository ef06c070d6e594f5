"""Orders in which the springs the solver takes are swept one after the other, chosen so
that a sweep has no handedness.

A Gauss-Seidel sweep in the springs' own order is not its own mirror image (y -> -y): the
residual of an unconverged sweep turns the braid one way (mechanics/CALIBRATION.md,
"Solver choices that were forced by measurements"). Two ways out: sweep in the order and
in its mirror image and average (``soft_mirror``, the "gauss_seidel" solver), or sweep
in colours closed under the mirror, so that one sweep is its own image
(``mirror_colouring``, the "xpbd" solver, at half the cost and parallel within a colour).
"""

from __future__ import annotations

import numpy as np

from .geometry import BodyGeometry


def soft_mirror(g: BodyGeometry, nsoft: int) -> np.ndarray:
    """(nsoft,) int: for each of the first ``nsoft`` springs of the solve order (the soft
    springs, the springs before the fibers; all of them for "xpbd"), the spring among
    them that is its mirror image under y -> -y (the same kind, the mirrored nodes), or
    itself where the mesh has none (a mesh that is not the tube's, as the tests' rigid
    block: the mirror is an involution, so no other spring has it for an image)."""
    m = g.mirror_nodes
    index = {}
    for c in range(nsoft):
        i, j = g.springs[c]
        index.setdefault((int(g.kinds[c]), frozenset((int(i), int(j)))), []).append(c)
    out = np.empty(nsoft, int)
    for c in range(nsoft):
        kind, (i, j) = int(g.kinds[c]), g.springs[c]
        own = index[(kind, frozenset((int(i), int(j))))]
        images = index.get((kind, frozenset((int(m[i]), int(m[j])))), own)
        out[c] = images[own.index(c)]  # a pair that appears twice is paired with its image in order
    return out


def mirror_colouring(g: BodyGeometry, nsoft: int) -> tuple[np.ndarray, list[int]]:
    """The first ``nsoft`` springs (``soft_mirror``'s) as items in colours: (items,
    starts). ``items`` (n, 2) int32, each a spring and -1, or a spring and its mirror
    image where the two share a node (a node on the mirror plane: they are projected
    together, both from the same positions, Jacobi-like, so that neither goes first);
    colour k is ``items[starts[k]:starts[k + 1]]``. No two items of a colour share a
    node, so a colour's items may run in any order or at once, and every colour holds
    each of its springs' mirror images, so a sweep colour after colour is its own mirror
    image.
    First-fit colouring of the mirror pairs in the springs' order (deterministic)."""
    mirror = soft_mirror(g, nsoft)
    springs = g.springs[:nsoft]
    orbits = []  # (the items of a spring and its mirror image, their nodes)
    for c in range(nsoft):
        m = int(mirror[c])
        if m < c:
            continue
        nodes_c, nodes_m = {int(n) for n in springs[c]}, {int(n) for n in springs[m]}
        if m == c:
            orbits.append(([(c, -1)], nodes_c))
        elif nodes_c & nodes_m:
            orbits.append(([(c, m)], nodes_c | nodes_m))
        else:
            orbits.append(([(c, -1), (m, -1)], nodes_c | nodes_m))
    colours: list[tuple[list, set]] = []
    for items, nodes in orbits:
        for held, used in colours:
            if not used & nodes:
                held.extend(items)
                used |= nodes
                break
        else:
            colours.append((list(items), set(nodes)))
    order = [item for held, _ in colours for item in held]
    starts = np.cumsum([0] + [len(held) for held, _ in colours]).tolist()
    return np.asarray(order, np.int32).reshape(-1, 2), starts
