"""Sampling stage: Halton-spline or Gaussian noise added to the mean plan, clamped to the limits.

Conventions: controls are ``(K, T, nu)`` arrays, the plan is ``(T, nu)``; the Halton dimension of knot ``j``
of control ``i`` is ``d = j * nu + i``; non-reserved sample ``k`` takes Halton point index
``k - reserved + 1`` (index 0 would be the origin); each digit of dimension ``d`` passes through the digit table
``permutations[d]`` (the identity for the textbook sequence, a random permutation for the scrambled one).
Sample indices are global: a shard that holds samples
``first_sample, first_sample + 1, ...`` of a larger set passes ``first_sample`` and draws exactly the noise the
whole set would give those samples.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # never differentiated: forward code only

__all__ = [
    "radical_inverse",
    "scrambled_radical_inverse",
    "inverse_normal",
    "clamp_control",
    "sample_halton_knots",
    "sample_spline",
    "sample_gaussian",
    "clamp_plan",
]

_SQRT2 = wp.constant(1.4142135623730951)
_U_EPS = wp.constant(1.0e-7)


@wp.func
def radical_inverse(index: int, base: int) -> float:
    """Van der Corput radical inverse of ``index`` in ``base``: the Halton coordinate of that base."""
    result = float(0.0)
    inv_base = 1.0 / float(base)
    factor = inv_base
    i = index
    while i > 0:
        result += factor * float(i % base)
        i = i // base
        factor *= inv_base
    return result


@wp.func
def scrambled_radical_inverse(index: int, base: int, permutations: wp.array2d[int], d: int) -> float:
    """The radical inverse of ``index`` in ``base`` with every digit mapped by ``permutations[d]``."""
    result = float(0.0)
    inv_base = 1.0 / float(base)
    factor = inv_base
    i = index
    while i > 0:
        result += factor * float(permutations[d, i % base])
        i = i // base
        factor *= inv_base
    return result


@wp.func
def inverse_normal(u: float) -> float:
    """Standard normal quantile of ``u`` in (0, 1); ``u`` is kept ``1e-7`` away from 0 and 1."""
    v = wp.clamp(u, _U_EPS, 1.0 - _U_EPS)
    return _SQRT2 * wp.erfinv(2.0 * v - 1.0)


@wp.func
def clamp_control(value: float, lower: float, upper: float) -> float:
    """The control limits: ``min(max(value, lower), upper)``."""
    return wp.min(wp.max(value, lower), upper)


@wp.func
def iteration_seed(seed: int, iteration: int) -> int:
    """A seed for one iteration's random numbers, mixed from the user seed and the iteration count."""
    state = wp.rand_init(seed, iteration)
    return wp.randi(state)


@wp.kernel
def sample_halton_knots(
    seed: int,
    iteration: wp.array[int],
    shifted: int,
    primes: wp.array[int],
    permutations: wp.array2d[int],
    reserved: int,
    first_sample: int,
    shift: wp.array[float],
    knots: wp.array2d[float],
):
    """Standard normal knot noise ``knots[k, d] = z(frac(halton(k - reserved + 1, primes[d]) + shift[d]))``.

    ``halton`` maps each digit through ``permutations[d]`` (see :func:`wmppi.halton.digit_permutations`).

    The Cranley-Patterson shift ``shift[d]`` is uniform in [0, 1), new for every iteration (written by the
    threads of row 0), or zero when ``shifted == 0``. Rows of reserved slots are left untouched.
    """
    k, d = wp.tid()
    offset = float(0.0)
    if shifted != 0:
        offset = wp.randf(wp.rand_init(iteration_seed(seed, iteration[0]), d))
    if k == 0:
        shift[d] = offset
    g = k + first_sample
    if g < reserved:
        return
    u = scrambled_radical_inverse(g - reserved + 1, primes[d], permutations, d) + offset
    knots[k, d] = inverse_normal(u - wp.floor(u))


@wp.kernel
def sample_spline(
    plan: wp.array2d[float],
    sigma: wp.array[float],
    basis: wp.array2d[float],
    knots: wp.array2d[float],
    u_min: wp.array[float],
    u_max: wp.array[float],
    mean_slot: int,
    zero_slot: int,
    first_sample: int,
    controls: wp.array3d[float],
):
    """``controls[k, t, i] = clamp(plan[t, i] + sigma[i] * sum_j basis[t, j] * knots[k, j * nu + i])``.

    The reserved slots hold the clamped mean (``mean_slot``) and the clamped zero action (``zero_slot``);
    -1 disables a slot.
    """
    k, t, i = wp.tid()
    lower = u_min[i]
    upper = u_max[i]
    g = k + first_sample
    if g == zero_slot:
        controls[k, t, i] = clamp_control(0.0, lower, upper)
        return
    value = plan[t, i]
    if g != mean_slot:
        nu = plan.shape[1]
        noise = float(0.0)
        for j in range(basis.shape[1]):
            noise += basis[t, j] * knots[k, j * nu + i]
        value += sigma[i] * noise
    controls[k, t, i] = clamp_control(value, lower, upper)


@wp.kernel
def sample_gaussian(
    plan: wp.array2d[float],
    sigma: wp.array[float],
    seed: int,
    iteration: wp.array[int],
    u_min: wp.array[float],
    u_max: wp.array[float],
    mean_slot: int,
    zero_slot: int,
    first_sample: int,
    controls: wp.array3d[float],
):
    """``controls[k, t, i] = clamp(plan[t, i] + sigma[i] * n)`` with ``n`` standard normal per entry."""
    k, t, i = wp.tid()
    lower = u_min[i]
    upper = u_max[i]
    g = k + first_sample
    if g == zero_slot:
        controls[k, t, i] = clamp_control(0.0, lower, upper)
        return
    value = plan[t, i]
    if g != mean_slot:
        entry = (g * plan.shape[0] + t) * plan.shape[1] + i
        state = wp.rand_init(iteration_seed(seed, iteration[0]), entry)
        value += sigma[i] * wp.randn(state)
    controls[k, t, i] = clamp_control(value, lower, upper)


@wp.kernel
def clamp_plan(plan: wp.array2d[float], u_min: wp.array[float], u_max: wp.array[float]):
    """Clamp a ``(T, nu)`` plan to the control limits in place."""
    t, i = wp.tid()
    plan[t, i] = clamp_control(plan[t, i], u_min[i], u_max[i])
