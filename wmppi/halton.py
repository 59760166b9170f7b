"""Host-side set-up of Halton sampling: the prime bases, computed once."""

from __future__ import annotations

import numpy as np

__all__ = ["first_primes"]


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
