"""An object's Taichi fields in one SNode tree.

Taichi's CPU and CUDA backends hold at most 512 SNode trees per process, and
``ti.field(dtype, shape=...)`` makes a tree per field: a process that built a dozen
simulations (some 50 fields each) crashed inside Taichi. A ``FieldGroup`` places all of
an object's fields in one tree and fills the constant ones once the tree exists: a
simulation (field, body, coupling) takes three trees, so a process can build about 170.
Trees are not freed: in Taichi 1.7.4, a field declared after ``SNodeTree.destroy()``
came out with members of different shapes (tests/unit/test_alloc.py's first version).
Used by the field, the body and the coupling (``mechanics`` imports it from here).
"""

import numpy as np
import taichi as ti


class FieldGroup:
    def __init__(self):
        self._builder = ti.FieldsBuilder()
        self._fills = []
        self.tree = None

    def field(self, dtype, shape, n: int | None = None, fill: np.ndarray | None = None):
        """A scalar field (a vector field of ``n`` components when given) of ``shape``;
        ``fill``: its values, copied in at ``finalize``."""
        f = ti.field(dtype) if n is None else ti.Vector.field(n, dtype)
        shape = tuple(shape) if isinstance(shape, (tuple, list)) else (int(shape),)
        if shape:
            self._builder.dense(ti.axes(*range(len(shape))), shape).place(f)
        else:
            self._builder.place(f)
        if fill is not None:
            self._fills.append((f, fill))
        return f

    def finalize(self) -> None:
        """Allocate the tree (the fields are usable from here on) and fill the constants."""
        self.tree = self._builder.finalize()
        for f, values in self._fills:
            f.from_numpy(values)
        self._fills = []
