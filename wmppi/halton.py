"""Host-side set-up of Halton sampling: the prime bases and the digit permutations, computed once."""

from __future__ import annotations

import numpy as np

__all__ = ["first_primes", "digit_permutations"]

_SCRAMBLE_STREAM = 0x48414C54  # keeps the permutations' random stream apart from other uses of the seed


def first_primes(count: int) -> np.ndarray:
    """The first ``count`` primes (2, 3, 5, ...), the bases of the Halton dimensions."""
    if count < 1:
        return np.zeros(0, dtype=np.int32)
    # the count-th prime is below n (ln n + ln ln n) for n >= 6
    n = max(15, int(count * (np.log(count) + np.log(max(np.log(count), 1.0))) + 10))
    sieve = np.ones(n + 1, dtype=bool)
    sieve[:2] = False
    for p in range(2, int(n**0.5) + 1):
        if sieve[p]:
            sieve[p * p :: p] = False
    return np.flatnonzero(sieve)[:count].astype(np.int32)


def digit_permutations(bases, *, seed: int, scramble: bool) -> np.ndarray:
    """``(len(bases), max(bases))`` digit tables: row ``d`` maps a digit of base ``bases[d]`` to its image.

    With ``scramble`` each row is a random permutation of ``1 .. b-1`` (digit 0 stays 0, so the expansion of
    an index stays finite), drawn once from ``seed``: the scrambled Halton sequence of Faure and Lemieux,
    whose high dimensions no longer correlate. Without it each row is the identity (the textbook sequence).
    Entries past ``b - 1`` are unused and hold 0.
    """
    bases = np.asarray(bases, dtype=np.int64).reshape(-1)
    width = int(bases.max()) if bases.size else 1
    table = np.zeros((bases.size, width), dtype=np.int32)
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, (int(seed) >> 32) & 0xFFFFFFFF, _SCRAMBLE_STREAM])
    for d, b in enumerate(bases):
        rest = np.arange(1, b, dtype=np.int32)
        table[d, 1:b] = rng.permutation(rest) if scramble else rest
    return table
