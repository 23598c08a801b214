"""The seeds of a packing: LIGGGHTS takes primes above 10000 for its insertion and size
distribution; packing n uses the (2n)-th and (2n+1)-th, as common/parse.h's seed_for_index."""
from __future__ import annotations


def is_prime(n: int) -> bool:
    """Deterministic primality test (trial division by 6k +- 1)."""
    if n < 2:
        return False
    if n % 2 == 0 or n % 3 == 0:
        return n in (2, 3)
    d = 5
    while d * d <= n:
        if n % d == 0 or n % (d + 2) == 0:
            return False
        d += 6
    return True


def prime_above_10000(index: int) -> int:
    """The index-th prime greater than 10000 (0 -> 10007), as common/parse.h's seed_for_index."""
    found, n = -1, 10000
    while found < index:
        n += 1
        if is_prime(n):
            found += 1
    return n


def packing_seeds(packing: int) -> dict:
    """The two LIGGGHTS seeds of packing number `packing` (0, 1, ...): insertion and sizes."""
    return {
        "seed": prime_above_10000(2 * packing),
        "seed_sizes": prime_above_10000(2 * packing + 1),
    }
