"""Sampling kernels against the NumPy reference and textbook values."""

import numpy as np
import pytest
import warp as wp

from wmppi import reference as ref
from wmppi.halton import digit_permutations, first_primes
from wmppi.kernels import sampling
from wmppi.spline import knot_times, spline_basis


@wp.kernel
def _radical_inverse(indices: wp.array[int], bases: wp.array[int], out: wp.array2d[float]):
    i, b = wp.tid()
    out[i, b] = sampling.radical_inverse(indices[i], bases[b])


@wp.kernel
def _inverse_normal(u: wp.array[float], out: wp.array[float]):
    i = wp.tid()
    out[i] = sampling.inverse_normal(u[i])


def _identity(primes, device):
    """The digit tables of the textbook (unscrambled) sequence."""
    return wp.array(digit_permutations(primes, seed=0, scramble=False), device=device)


def test_primes():
    assert first_primes(10).tolist() == [2, 3, 5, 7, 11, 13, 17, 19, 23, 29]
    assert first_primes(1000)[-1] == 7919
    assert first_primes(300).tolist() == ref.prime_bases(300)  # the sieve against the reference's trial division


def test_halton_equals_textbook_radical_inverse(device):
    # base 2: 1/2, 1/4, 3/4, 1/8, 5/8; base 3: 1/3, 2/3, 1/9, 4/9, 7/9; base 5: 1/5 ... 1/25
    indices = np.arange(1, 6, dtype=np.int32)
    bases = np.array([2, 3, 5], dtype=np.int32)
    out = wp.zeros((5, 3), dtype=float, device=device)
    wp.launch(_radical_inverse, dim=(5, 3), inputs=[wp.array(indices, device=device),
                                                    wp.array(bases, device=device), out], device=device)
    expected = np.array([[1 / 2, 1 / 3, 1 / 5], [1 / 4, 2 / 3, 2 / 5], [3 / 4, 1 / 9, 3 / 5],
                         [1 / 8, 4 / 9, 4 / 5], [5 / 8, 7 / 9, 1 / 25]])
    np.testing.assert_allclose(out.numpy(), expected, rtol=1e-6)
    # and against the independent reference on many indices and large bases
    indices = np.arange(0, 3000, 7, dtype=np.int32)
    bases = first_primes(40)
    out = wp.zeros((len(indices), len(bases)), dtype=float, device=device)
    wp.launch(_radical_inverse, dim=out.shape, inputs=[wp.array(indices, device=device),
                                                       wp.array(bases, device=device), out], device=device)
    np.testing.assert_allclose(out.numpy(), ref.halton_points(indices, bases), atol=2e-7)


def test_normal_mapping(device):
    u = (np.arange(20000) + 0.5) / 20000
    out = wp.zeros(len(u), dtype=float, device=device)
    wp.launch(_inverse_normal, dim=len(u), inputs=[wp.array(u.astype(np.float32), device=device), out], device=device)
    z = out.numpy()
    assert abs(z.mean()) < 1e-3 and abs(z.std() - 1.0) < 2e-3
    np.testing.assert_allclose(z, ref.normal_quantile(u), rtol=1e-4, atol=1e-4)  # float32 u and erfinv
    assert np.all(np.isfinite(z))


@pytest.mark.parametrize("degree", [1, 2, 3])
@pytest.mark.parametrize("horizon, n_knots", [(4, 4), (7, 4), (16, 6), (33, 5), (64, 8), (8, 5), (20, 12)])
def test_spline_passes_through_knots_and_matches_scipy(horizon, n_knots, degree):
    if degree >= n_knots:
        pytest.skip("degree must be below n_knots")
    basis = spline_basis(horizon, n_knots, degree)
    assert basis.shape == (horizon, n_knots)
    np.testing.assert_allclose(basis, ref.spline_matrix(horizon, n_knots, degree), atol=1e-10)
    np.testing.assert_allclose(basis.sum(axis=1), 1.0, atol=1e-10)  # a constant is reproduced
    times = knot_times(horizon, n_knots)
    on_grid = np.isclose(times, np.round(times))
    assert on_grid[0] and on_grid[-1]
    knots = np.random.default_rng(0).normal(size=n_knots)
    at_knots = (basis @ knots)[np.round(times[on_grid]).astype(int)]
    np.testing.assert_allclose(at_knots, knots[on_grid], atol=1e-10)


def _halton_samples(device, K, T, nu, n_knots, degree, mean_slot, zero_slot, rng):
    plan = rng.normal(size=(T, nu))
    sigma = rng.uniform(0.1, 2.0, nu)
    u_min, u_max = -np.full(nu, 1.5), np.full(nu, 1.5)
    shift = rng.uniform(size=n_knots * nu)
    primes = first_primes(n_knots * nu)
    reserved = int(mean_slot >= 0) + int(zero_slot >= 0)
    out = wp.zeros((K, T, nu), dtype=float, device=device)
    f32 = lambda a: wp.array(np.asarray(a, dtype=np.float32), device=device)  # noqa: E731
    # the fixed-shift kernel gives the unshifted points; the shift is added by the spline test below
    knots = wp.zeros((K, n_knots * nu), dtype=float, device=device)
    shift_out = wp.zeros(n_knots * nu, dtype=float, device=device)
    wp.launch(sampling.sample_halton_knots, dim=knots.shape,
              inputs=[0, wp.zeros(1, dtype=int, device=device), 0, wp.array(primes, device=device),
                      _identity(primes, device), reserved, 0,
                      shift_out, knots], device=device)
    unshifted = ref.halton_points(np.maximum(np.arange(K) - reserved + 1, 0), primes)
    z = knots.numpy()[reserved:]
    np.testing.assert_allclose(z, ref.normal_quantile(unshifted[reserved:]), rtol=1e-4, atol=1e-4)
    # shifted knots from the reference, then the spline kernel
    z = ref.normal_quantile(np.mod(unshifted + shift, 1.0))
    wp.launch(sampling.sample_spline, dim=(K, T, nu),
              inputs=[f32(plan), f32(sigma), f32(spline_basis(T, n_knots, degree)), f32(z), f32(u_min), f32(u_max),
                      mean_slot, zero_slot, 0, out], device=device)
    expected = ref.sample_controls(plan, sigma, u_min, u_max, samples=K, shift=shift, n_knots=n_knots,
                                   degree=degree, primes=primes, mean_slot=mean_slot, zero_slot=zero_slot)
    return out.numpy(), expected, plan, u_min, u_max


@pytest.mark.parametrize("K, T, nu, n_knots, degree", [(1, 2, 1, 2, 1), (7, 8, 3, 4, 2), (257, 16, 12, 5, 3),
                                                        (300, 64, 2, 12, 2), (33, 3, 5, 3, 1)])
def test_halton_spline_samples_match_reference(device, rng, K, T, nu, n_knots, degree):
    mean_slot, zero_slot = (-1, -1) if K == 1 else (0, 1 if K > 2 else -1)
    got, expected, plan, u_min, u_max = _halton_samples(device, K, T, nu, n_knots, degree, mean_slot, zero_slot, rng)
    # float32 kernels vs float64 reference: sums of a few normal quantiles, tail noise included
    np.testing.assert_allclose(got, expected, atol=5e-4, rtol=1e-4)
    assert np.all(got >= u_min - 1e-6) and np.all(got <= u_max + 1e-6)
    if mean_slot == 0:
        np.testing.assert_allclose(got[0], np.clip(plan, u_min, u_max), atol=1e-6)
    if zero_slot == 1:
        assert np.all(got[1] == 0.0)


def test_clamp_semantics(device):
    plan = wp.array(np.array([[-5.0, 0.5], [3.0, -0.25]], dtype=np.float32), device=device)
    lo = wp.array(np.array([-1.0, 0.0], dtype=np.float32), device=device)
    hi = wp.array(np.array([1.0, 0.0], dtype=np.float32), device=device)
    wp.launch(sampling.clamp_plan, dim=(2, 2), inputs=[plan, lo, hi], device=device)
    np.testing.assert_array_equal(plan.numpy(), [[-1.0, 0.0], [1.0, 0.0]])


def test_shift_is_uniform_changes_per_iteration_and_is_applied(device):
    D, K = 4000, 3
    primes = wp.array(first_primes(D), device=device)
    ident = _identity(first_primes(D), device)
    shift = wp.zeros(D, dtype=float, device=device)
    knots = wp.zeros((K, D), dtype=float, device=device)
    it = wp.zeros(1, dtype=int, device=device)
    wp.launch(sampling.sample_halton_knots, dim=(K, D), inputs=[7, it, 1, primes, ident, 1, 0, shift, knots],
              device=device)
    a = shift.numpy().copy()
    assert 0.0 <= a.min() and a.max() < 1.0 and abs(a.mean() - 0.5) < 0.02
    h = ref.halton_points([1, 2], first_primes(D))
    np.testing.assert_allclose(knots.numpy()[1:], ref.normal_quantile(np.mod(h + a, 1.0)), rtol=1e-3, atol=1e-3)
    assert np.all(knots.numpy()[0] == 0.0)  # the reserved row is untouched
    it.fill_(1)
    wp.launch(sampling.sample_halton_knots, dim=(K, D), inputs=[7, it, 1, primes, ident, 1, 0, shift, knots],
              device=device)
    assert not np.allclose(a, shift.numpy())
    wp.launch(sampling.sample_halton_knots, dim=(K, D), inputs=[7, it, 0, primes, ident, 1, 0, shift, knots],
              device=device)
    assert np.all(shift.numpy() == 0.0)


@pytest.mark.parametrize("K, T, nu", [(1, 1, 1), (500, 1, 12), (129, 64, 3)])
def test_gaussian_samples(device, K, T, nu):
    plan = np.full((T, nu), 0.25, dtype=np.float32)
    sigma = np.linspace(0.5, 2.0, nu).astype(np.float32)
    out = wp.zeros((K, T, nu), dtype=float, device=device)
    big = wp.array(np.full(nu, 1e6, dtype=np.float32), device=device)
    mean_slot = 0 if K > 1 else -1
    wp.launch(sampling.sample_gaussian, dim=(K, T, nu),
              inputs=[wp.array(plan, device=device), wp.array(sigma, device=device), 3,
                      wp.zeros(1, dtype=int, device=device), wp.array(-big.numpy(), device=device), big,
                      mean_slot, -1, 0, out], device=device)
    u = out.numpy()
    assert np.all(np.isfinite(u))
    if K > 1:
        np.testing.assert_array_equal(u[0], plan)
    if K * T >= 500:
        z = (u[1:] - plan) / sigma
        assert abs(z.mean()) < 0.1 and abs(z.std() - 1.0) < 0.1


def test_reference_halton_is_the_scalar_radical_inverse():
    indices = [0, 1, 2, 3, 17, 1000, 4095]
    bases = [2, 3, 7, 97]
    expected = [[ref.radical_inverse(i, b) for b in bases] for i in indices]
    np.testing.assert_allclose(ref.halton_points(indices, bases), expected, rtol=1e-12)
    assert ref.radical_inverse(6, 2) == 0.375  # 110 -> 0.011
