"""wormfield.device: the Writer, which sets several fields in one kernel as from_numpy sets
each, and a FieldGroup renewed to what it held when finalized."""

import numpy as np
import pytest
import taichi as ti

from wormfield.device import FieldGroup, Writer


def test_a_writer_sets_each_field_as_from_numpy_would():
    """Scalar and vector fields of different shapes and types (f64, f32, i32, u32),
    arrays, arrays broadcast and numbers: each field holds what its own ``from_numpy``
    of the same values gives (the f32 field rounded as NumPy rounds); a call with
    another pattern of numbers and arrays overwrites the first."""
    mem = FieldGroup()
    fields = (mem.field(ti.f64, (3, 4)), mem.field(ti.f32, 5), mem.field(ti.i32, (2, 3), n=2),
              mem.field(ti.u32, 4), mem.field(ti.f64, (2, 2), n=3))
    mem.finalize()
    rng = np.random.default_rng(1)
    values = (rng.normal(size=(3, 4)), rng.normal(size=5), rng.integers(-9, 9, (2, 3, 2)),
              np.array([0, 1, 2**31 + 7, 2**32 - 1]), 2.5)
    assert not isinstance(values[-1], np.ndarray)  # a number, the vector field's every component
    write = Writer(*fields)
    write(*[np.zeros(1)] * len(fields))
    assert fields[4].to_numpy().max() == 0.0
    write(*values)
    for f, v in zip(fields, values):
        got = f.to_numpy()
        want = np.broadcast_to(np.asarray(v), got.shape).astype(got.dtype)
        assert np.array_equal(got, want), (f.dtype, got, want)
    assert fields[1].to_numpy().dtype == np.float32 and fields[3].to_numpy()[2] == 2**31 + 7


def test_a_writer_refuses_the_wrong_number_of_arrays():
    mem = FieldGroup()
    a = mem.field(ti.f64, 2)
    mem.finalize()
    with pytest.raises(TypeError, match="1 values for 2 fields"):
        Writer(a, a)(1.0)


def test_a_writer_refuses_a_0d_field():
    mem = FieldGroup()
    a = mem.field(ti.f64, ())
    mem.finalize()
    with pytest.raises(ValueError, match="one or more axes"):
        Writer(a)


def test_a_renewed_group_holds_what_it_held_when_finalized():
    """``FieldGroup.renew``: the constants filled again, every other field zero (as Taichi
    allocates it), a 0-d vector field too, whatever was written since; 40 fields, more
    than one kernel's 32 (a static unroll of more makes Taichi warn)."""
    mem = FieldGroup()
    const = mem.field(ti.f64, (3, 2), fill=np.arange(6.0).reshape(3, 2))
    ints = mem.field(ti.i32, 4, n=2, fill=np.arange(8).reshape(4, 2))
    state = [mem.field(ti.f64, 5) for _ in range(37)]
    gravity = mem.field(ti.f64, (), n=3)
    mem.finalize()
    Writer(const, ints)(-1.0, 7)
    for some in (state[:20], state[20:]):  # a Writer of 20 fields: no warning either
        Writer(*some)(*[3.0] * len(some))
    gravity[None] = [1.0, 2.0, 3.0]
    mem.renew()
    assert np.array_equal(const.to_numpy(), np.arange(6.0).reshape(3, 2))
    assert np.array_equal(ints.to_numpy(), np.arange(8).reshape(4, 2))
    assert all(f.to_numpy().max() == 0.0 == f.to_numpy().min() for f in state)
    assert np.array_equal(gravity.to_numpy(), np.zeros(3))
