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
    # kernels sum to one up to rounding
    "kernel_sum": 1e-12,
}
