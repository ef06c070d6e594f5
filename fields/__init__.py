"""Neural fields: the seed paper's continuum Wilson-Cowan controller (eq. 6).

Pure numerics; Taichi must be set up first (``wormfield.runtime.init``).
``FieldParams`` and ``ReferenceField`` need no Taichi; ``NeuralField`` is imported lazily
so that importing this package never touches Taichi.
"""

from .params import BOUNDARIES, GROUPS, INTEGRATORS, POPULATIONS, FieldParams

__all__ = ["FieldParams", "NeuralField", "GROUPS", "POPULATIONS", "BOUNDARIES", "INTEGRATORS"]


def __getattr__(name):
    if name == "NeuralField":
        from .field import NeuralField
        return NeuralField
    raise AttributeError(name)
