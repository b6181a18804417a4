"""The fast path selects exactly the reference's samples, in the same order."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sampler
from sampler import reference


def asymmetric_weight(d, i, j, d_max):
    """A non-symmetric, non-negative weight that depends on the receiver's index."""
    return np.clip(1.0 - d * (1.0 + (i % 3)) / d_max, 0.0, None) ** 4


def density_weight(points):
    """Sec. 5.2's non-symmetric distance dhat_ij = d_ij (3 - 2 I(x_i)), I(x) = x_0 here; it
    looks positions up by the documented flat indices into points.reshape(-1, D)."""
    flat = np.asarray(points).reshape(-1, np.shape(points)[-1])

    def weight(d, i, j, d_max):
        dhat = d * (3.0 - 2.0 * flat[i, 0])
        return (1.0 - np.minimum(dhat, d_max) / d_max) ** 8

    return weight


def magenta_weight(d, i, j, d_max):
    """Fig. 13: w = d_max / d - 3 (negative beyond d_max / 3: the sequential fallback)."""
    return d_max / np.maximum(d, 1e-9) - 3.0


WEIGHTS = {"default": None, "asymmetric": asymmetric_weight, "magenta": magenta_weight}


def both(points, n, **options):
    fast = sampler.eliminate(points, n, **options)
    ref = reference.eliminate(points, n, **options)
    assert fast.dtype == np.int64 and ref.dtype == np.int64
    np.testing.assert_array_equal(fast, ref)
    return fast


@settings(max_examples=80, deadline=None)
@given(
    dim=st.integers(2, 6),
    m=st.integers(8, 160),
    ratio=st.floats(1.2, 6.0),
    tiling=st.booleans(),
    progressive=st.booleans(),
    weight=st.sampled_from(sorted(WEIGHTS)),
    beta=st.sampled_from([0.0, 0.65, 1.0]),
    seed=st.integers(0, 2**32 - 1),
)
def test_single_set(dim, m, ratio, tiling, progressive, weight, beta, seed):
    rng = np.random.default_rng(seed)
    points = rng.random((m, dim))
    n = min(m - 1, max(1, round(m / ratio)))
    both(points, n, tiling=tiling, progressive=progressive, weight=WEIGHTS[weight], beta=beta)


@settings(max_examples=30, deadline=None)
@given(
    dim=st.integers(2, 4),
    k=st.integers(1, 9),
    m=st.integers(8, 100),
    tiling=st.booleans(),
    progressive=st.booleans(),
    density=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_batched_sets(dim, k, m, tiling, progressive, density, seed):
    rng = np.random.default_rng(seed)
    points = rng.random((k, m, dim))
    n = max(1, m // 4)
    weight = density_weight(points) if density else None
    out = both(points, n, tiling=tiling, progressive=progressive, weight=weight)
    assert out.shape == (k, n)
    for s in range(k):  # a batch is K independent calls
        single = density_weight(points[s]) if density else None
        np.testing.assert_array_equal(
            out[s], sampler.eliminate(points[s], n, tiling=tiling, progressive=progressive,
                                      weight=single))


@pytest.mark.parametrize("tiling", [True, False])
def test_lattice_ties(tiling):
    """A regular lattice: all weights tie, the lower index goes first everywhere."""
    g = (np.arange(12) + 0.5) / 12
    points = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    both(points, 36, tiling=tiling, progressive=True)


def test_duplicates_and_boundary():
    """Coincident points (distance 0) and points on both faces of the box (x = 0 and 1)."""
    rng = np.random.default_rng(3)
    points = rng.random((150, 2))
    points[50:70] = points[:20]
    points[70:80, 0] = 0.0
    points[80:90, 0] = 1.0
    both(points, 40, progressive=True)
    both(points, 40, tiling=False)


def test_clusters_and_large_radius():
    """Tight clusters, and 6D with few samples where d_max exceeds half the box."""
    rng = np.random.default_rng(4)
    centers = rng.random((6, 2))
    points = np.clip(centers[rng.integers(0, 6, 300)] + 0.01 * rng.standard_normal((300, 2)),
                     0, 1)
    both(points, 50, progressive=True)
    points6 = rng.random((64, 6))
    assert 2 * sampler.r_max(6, 16) > 0.5
    both(points6, 16, progressive=True)
    both(points6, 16, tiling=False, progressive=True)


def test_large_set_both_paths():
    """A set large enough for the fast path's parallel rounds and grid."""
    rng = np.random.default_rng(5)
    points = rng.random((40000, 2))
    fast = sampler.eliminate(points, 12000)
    ref = reference.eliminate(points, 12000)
    np.testing.assert_array_equal(fast, ref)


def test_many_sets_per_set_kernel():
    """Enough sets for the one-thread-per-set kernel, with the grid inside each set."""
    rng = np.random.default_rng(6)
    points = rng.random((16, 640, 2))
    both(points, 128, progressive=True)
    both(points, 128, tiling=False)


def test_per_set_kernel_with_sets_above_the_sequential_limit():
    """Sets of more than ``_SEQUENTIAL_MAX`` samples in the one-thread-per-set kernel run
    their first stage by rounds, the later ones sequentially (catches a wrong order or
    survivor set on either side of the switch)."""
    from sampler.schedule import _SEQUENTIAL_MAX

    m = _SEQUENTIAL_MAX + 3000
    points = np.random.default_rng(7).random((4, m, 2))
    both(points, m // 4, progressive=True)
