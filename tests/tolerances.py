"""Tolerances in one table, each with its reason."""

TOL = {
    # Taichi vs the NumPy reference, f64: the same sums in a different order (folded
    # symmetric taps); rounding differences of ~1e-16 per step, grown by the field's
    # chaotic-free but saturating dynamics over 500 steps stay far below 1e-9.
    "field_vs_reference_f64": 1e-9,
    # f32: each step rounds at ~6e-8 relative; over 500 steps of a saturating field the
    # error stays at the 1e-4 level (measured ~1e-5); a real bug gives O(0.1).
    "field_vs_reference_f32": 2e-3,
    # literal (five kernels) vs shortcut (one K_c convolution read at shifted rows): the
    # same sums, f64 rounding only.
    "literal_vs_shortcut": 1e-12,
    # the body on a GPU against the CPU, f32, 1 s of the prescribed wave: the same sums
    # compiled by another compiler round differently, and stick / slip grows the
    # difference (measured 7e-4 m on lavapipe); a wrong kernel is off by centimetres or
    # not finite
    "body_gpu_vs_cpu_f32": 5e-3,
    # kernels sum to one up to rounding
    "kernel_sum": 1e-12,
}
