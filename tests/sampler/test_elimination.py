"""Semantics of sampler.eliminate."""

import numpy as np
import pytest

import sampler


def test_shapes_and_dtype():
    rng = np.random.default_rng(0)
    out = sampler.eliminate(rng.random((300, 2)), 100)
    assert out.shape == (100,) and out.dtype == np.int64
    assert np.all(np.diff(out) > 0)  # not progressive: ascending indices
    batch = sampler.eliminate(rng.random((3, 300, 3)), 50, progressive=True)
    assert batch.shape == (3, 50) and batch.dtype == np.int64
    for row in batch:
        assert len(set(row.tolist())) == 50 and row.min() >= 0 and row.max() < 300


def test_integer_points_and_lists():
    pts = [[0.1, 0.2], [0.15, 0.22], [0.8, 0.9], [0.5, 0.5], [0.52, 0.49]]
    assert len(sampler.eliminate(pts, 3)) == 3
    grid = np.stack(np.meshgrid(np.arange(10), np.arange(10)), -1).reshape(-1, 2)
    out = sampler.eliminate(grid, 25, bounds=((0, 0), (10, 10)))
    assert len(out) == 25


def test_progressive_prefix_is_the_stage_survivor_set():
    """out[:n] is the plain selection; with beta = 0 each halving is a plain elimination of
    the previous survivors with d_max * 2**(1/D)."""
    rng = np.random.default_rng(1)
    points = rng.random((640, 2))
    n = 128
    d_max = 2 * sampler.r_max(2, n)
    prog = sampler.eliminate(points, n, progressive=True, beta=0.0, d_max=d_max)
    plain = sampler.eliminate(points, n, beta=0.0, d_max=d_max)
    assert set(prog.tolist()) == set(plain.tolist())
    size, survivors = n, np.sort(prog)
    while size >= 3:
        d_max *= 2 ** 0.5
        size //= 2
        stage = survivors[sampler.eliminate(points[survivors], size, beta=0.0, d_max=d_max)]
        assert set(prog[:size].tolist()) == set(stage.tolist()), size
        survivors = stage
    assert size == 2  # 128 -> 64 -> ... -> 4 -> 2, then stop


def test_progressive_default_keeps_first_stage_r_min():
    """With weight limiting on, the prefix sets still nest and cover the selection, every
    halving multiplies d_max by 2**(1/D) and keeps the first stage's 2 r_min (Sec. 5.1)."""
    from sampler.elimination import _fast_stage, _run_stages

    rng = np.random.default_rng(2)
    points = rng.random((500, 3))
    calls = []

    def spy(coords, ids, target, d_max, d_min, *rest):
        calls.append((coords.shape[1], target, d_max, d_min))
        return _fast_stage(coords, ids, target, d_max, d_min, *rest)

    prog = _run_stages(points, 100, progressive=True, stage=spy)
    assert set(prog.tolist()) == set(sampler.eliminate(points, 100).tolist())
    assert len(set(prog.tolist())) == 100
    assert [(size, target) for size, target, _, _ in calls] == [
        (500, 100), (100, 50), (50, 25), (25, 12), (12, 6), (6, 3), (3, 1)]
    first_d_max, first_d_min = calls[0][2], calls[0][3]
    assert first_d_min == pytest.approx(first_d_max * (1 - (100 / 500) ** 1.5) * 0.65)
    for k, (_, _, d_max, d_min) in enumerate(calls):
        assert d_min == first_d_min
        assert d_max == pytest.approx(first_d_max * 2 ** (k / 3))


def test_bounds_scale_invariance():
    """Doubling the box and the points (exact in floating point) selects the same samples."""
    rng = np.random.default_rng(3)
    points = rng.random((400, 2))
    a = sampler.eliminate(points, 100, progressive=True)
    b = sampler.eliminate(points * 2.0, 100, progressive=True, bounds=((0, 0), (2, 2)))
    np.testing.assert_array_equal(a, b)


def test_tiling_sees_across_the_faces():
    """Samples at x = 0.02 and 0.98 are 0.04 apart on the torus (the closest pair: one goes,
    the lower index on a tie) and not neighbours without tiling (then the pair 2, 3 is)."""
    points = np.array([[0.02, 0.5], [0.98, 0.5], [0.5, 0.5], [0.6, 0.5]])
    tiled = sampler.eliminate(points, 3, d_max=0.2, beta=0.0)
    open_ = sampler.eliminate(points, 3, d_max=0.2, beta=0.0, tiling=False)
    np.testing.assert_array_equal(tiled, [1, 2, 3])
    np.testing.assert_array_equal(open_, [0, 1, 3])


def test_dimensions_sets_d_max():
    """Samples in 3D on the plane z = 0.5 with dimensions=2 use the 2D r_max."""
    rng = np.random.default_rng(4)
    flat = rng.random((600, 2))
    points = np.column_stack([flat, np.full(600, 0.5)])
    a = sampler.eliminate(points, 150, dimensions=2)
    b = sampler.eliminate(flat, 150)
    np.testing.assert_array_equal(a, b)


def test_weight_sees_flat_indices_and_d_max():
    rng = np.random.default_rng(5)
    points = rng.random((2, 200, 2))
    seen = []

    def weight(d, i, j, d_max):
        seen.append((i.min(), i.max(), j.min(), j.max(), d.max(), d_max))
        return (1 - d / d_max) ** 8

    sampler.eliminate(points, 50, weight=weight)
    lo_i, hi_i, lo_j, hi_j, d_hi, d_max = seen[0]
    assert lo_i >= 0 and hi_i >= 200 and hi_i < 400  # set 1's samples are 200..399
    assert d_hi <= d_max == pytest.approx(2 * sampler.r_max(2, 50))


def test_custom_weight_equal_to_default_gives_default():
    """beta = 0 default weight written as a callable: the same selection."""
    rng = np.random.default_rng(6)
    points = rng.random((500, 2))
    a = sampler.eliminate(points, 100, beta=0.0)
    b = sampler.eliminate(points, 100, weight=lambda d, i, j, d_max: (1 - d / d_max) ** 8)
    np.testing.assert_array_equal(a, b)


def test_magenta_noise_clusters():
    """Fig. 13: w = d_max / d - 3 favours clusters: a smaller rho than blue noise."""
    rng = np.random.default_rng(7)
    points = rng.random((3000, 2))
    magenta = sampler.eliminate(points, 1000,
                                weight=lambda d, i, j, d_max: d_max / np.maximum(d, 1e-9) - 3)
    blue = sampler.eliminate(points, 1000)
    assert sampler.rho(points[magenta])[1] < sampler.rho(points[blue])[1] - 0.1


def test_density_adaptive_distance():
    """Sec. 5.2: dhat_ij = d_ij (3 - 2 I(x_i)) with r_max = 3 r_max,2 stretches distances where
    the intensity I is low: fewer eliminations there, denser samples (Fig. 12 stipples dark
    image regions)."""
    rng = np.random.default_rng(8)
    points = rng.random((20000, 2))
    intensity = points[:, 0]  # I(x) = x

    def weight(d, i, j, d_max):
        dhat = d * (3 - 2 * intensity[i])
        return (1 - np.minimum(dhat, d_max) / d_max) ** 8

    n = 4000
    out = sampler.eliminate(points, n, weight=weight, d_max=2 * 3 * sampler.r_max(2, n))
    bright = np.mean(points[out, 0] > 0.5)
    assert bright < 0.4


def test_key_packing_limits():
    """Keys are w << bits | index; keys_fit guards int64 (else the sequential path runs)."""
    from sampler.keys import key_bits, keys_fit

    assert key_bits(320) == 9 and key_bits(2) == 1 and key_bits(3_000_000) == 22
    assert keys_fit(100, key_bits(3_000_000)) and not keys_fit(2**10, key_bits(3_000_000))
    assert keys_fit(2**22, key_bits(320)) and not keys_fit(2**23, key_bits(320))


def test_small_then_large_set_in_a_fresh_process():
    """A small set (one compiled schedule) first, then a large one (the parallel graph): the
    cached layout code must work from both (a numba boxing failure once broke the second)."""
    import subprocess
    import sys

    code = ("import numpy as np, sampler; rng = np.random.default_rng(0); "
            "sampler.eliminate(rng.random((300, 2)), 100); "
            "print(len(sampler.eliminate(rng.random((30000, 2)), 10000)))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[-1] == "10000"
