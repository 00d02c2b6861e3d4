"""Shape buckets: sizes that fix compiled shapes are rounded up to a few values, so that
similar instances (a few robots more, a roadmap a little larger) reuse one compiled kernel.

The buckets are ``1, 2, 3, 4`` and then ``2^k * (1, 1.25, 1.5, 1.75)``: 5, 6, 7, 8, 10, 12,
14, 16, 20, 24, 28, 32, 40, ...; one bucket is at most 1.25 times the one below.
"""

from __future__ import annotations


def bucket(n: int) -> int:
    """The smallest bucket ``>= n`` (``n >= 0``)."""
    n = int(n)
    if n <= 4:
        return max(n, 0)
    k = (n - 1).bit_length() - 3  # 2^(k+2) < n <= 2^(k+3)
    step = 1 << k
    return -(-n // step) * step
