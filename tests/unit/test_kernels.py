import numpy as np
import pytest

from wormfield.fields import FieldParams
from wormfield.fields import kernels as K
from tests.tolerances import TOL


def test_sigmoid_zero_and_bounds():
    p = FieldParams()
    assert abs(K.sigmoid(0.0, p)) < 1e-15  # S(0) = 1.05/21 - 0.05 = 0
    x = np.linspace(-50, 50, 10001)
    s = K.sigmoid(x, p)
    assert np.all(np.diff(s) >= 0)
    assert s.min() >= -p.sig_shift - 1e-15 and s.min() < -0.0499  # bounded negative output
    assert s.max() <= p.sig_gain - p.sig_shift + 1e-15 and s.max() > 0.999


@pytest.mark.parametrize("sigma,radius,shift", [(4.0, 12, 0), (10.0, 30, 0), (10.0, 30, -12), (10.0, 30, 12)])
def test_axial_kernels_sum_to_one_with_their_offset(sigma, radius, shift):
    w = K.gaussian(sigma, radius, shift)
    u = np.arange(len(w)) - len(w) // 2
    assert abs(w.sum() - 1) < TOL["kernel_sum"]
    assert abs((u * w).sum() - shift) < 1e-9  # mean at the intended offset (u = x - y)
    assert np.allclose(w, w[::-1]) == (shift == 0)


def test_params_kernels_match_the_documented_offsets():
    p = FieldParams()
    ka = K.gaussian(p.sigma_i, p.radius_i, -p.offset)
    u = np.arange(len(ka)) - len(ka) // 2
    # K_a has its mass toward the head: Ia at y inhibits E at y - offset
    assert (u * ka).sum() == pytest.approx(-p.offset)


@pytest.mark.parametrize("n", [1, 3, 8, 32, 64])
def test_circumferential_kernel_periodic_and_normalised(n):
    w = K.circ_kernel(0.7, n, 3.0)
    assert abs(w.sum() - 1) < TOL["kernel_sum"]
    assert len(w) <= n and len(w) % 2 == 1
    assert np.allclose(w, w[::-1])


def test_ramp_is_the_papers_soft_padding():
    p = FieldParams()
    r = K.ramp(p)
    assert r[0] == 0 and r[-1] == 0
    assert np.all(r[15:135] == 1.0)  # 10 % of 150 cells at each end
    assert np.all(np.diff(r[:16]) > 0)
    assert np.all(K.ramp(p.replace(boundary="mirror")) == 1)


@pytest.mark.parametrize("mode,expect", [
    ("circular", [148, 149, 0, 149, 0, 1]),
    ("mirror", [1, 0, 0, 149, 149, 148]),
    ("zero", [-1, -1, 0, 149, -1, -1]),
])
def test_boundary_index_map(mode, expect):
    i = np.array([-2, -1, 0, 149, 150, 151])
    assert list(K.source_index(i, 150, mode)) == expect


def test_noise_is_standard_normal_and_reproducible():
    z = K.normal_noise(7, 3, np.arange(200000))
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01
    assert np.array_equal(z, K.normal_noise(7, 3, np.arange(200000)))
    assert not np.array_equal(z[:100], K.normal_noise(7, 4, np.arange(100)))


@pytest.mark.parametrize("key,value", [
    ("n_axial", 3), ("sigma_e", 0.0), ("offset", -1), ("boundary", "reflective"),
    ("integrator", "rk4"), ("dt", 1.2), ("ramp_fraction", 0.7), ("w_ee", float("nan")),
])
def test_bad_parameters_name_themselves(key, value):
    """As a config file names them (fields.KEY), and as the user's input (exit 2)."""
    from wormfield.errors import ConfigError

    with pytest.raises(ConfigError, match=f"^fields.{key} = "):
        FieldParams(**{key: value})


def test_coarse_to_fine_spatial_frequency_equals_the_full_search():
    """The two-pass search of fields.analysis.spatial_frequency against the plain argmax
    over all 2,000 trial frequencies, on noisy two-component kymographs."""
    from wormfield.fields import analysis as A

    rng = np.random.default_rng(0)
    for _ in range(100):
        n, T = int(rng.integers(40, 200)), int(rng.integers(5, 60))
        x, t = np.arange(n), np.arange(T)[:, None]
        kymo = (np.sin(2 * np.pi * (rng.uniform(0.005, 0.24) * x - 0.03 * t))
                + 0.5 * np.sin(2 * np.pi * rng.uniform(0.005, 0.24) * x) + 0.3 * rng.normal(size=(T, n)))
        ks, c, s, cc, ss, cs = A._fit_basis(n, 0.1, 0.25)
        seg, _ = A._interior(kymo, 0.1)
        yc, ys = seg @ c.T, seg @ s.T
        full = ks[np.argmax(((ss * yc ** 2 - 2 * cs * yc * ys + cc * ys ** 2) / (cc * ss - cs ** 2)).mean(0))]
        assert A.spatial_frequency(kymo) == full
