"""kernels/buckets.py: the shape buckets are the documented values, and bucket(n) is the
smallest of them not below n."""

import pytest

from jaxmrta.kernels import buckets


def documented_buckets(limit: int) -> list[int]:
    """``1, 2, 3, 4`` and then ``2^k * (1, 1.25, 1.5, 1.75)`` (the module docstring), up to
    ``limit``."""
    out = {1, 2, 3, 4}
    k = 0
    while 4 << k <= limit:
        out |= {(4 << k) * m // 4 for m in (4, 5, 6, 7)}
        k += 1
    return sorted(b for b in out if b <= limit)


def test_the_first_buckets_are_the_documented_ones():
    assert documented_buckets(40) == [1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16, 20, 24, 28, 32, 40]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 9, 11, 17, 31, 33, 41, 100, 1000, 4097])
def test_bucket_is_the_smallest_documented_bucket_not_below_n(n):
    expected = min(b for b in documented_buckets(2 * n + 8) if b >= n)
    assert buckets.bucket(n) == expected


def test_buckets_are_fixed_points_monotone_and_within_a_quarter():
    seen = [buckets.bucket(n) for n in range(0, 2050)]
    assert seen[0] == 0  # no robots: an empty shape
    assert seen == sorted(seen)  # monotone
    for n, b in enumerate(seen):
        assert b >= n and buckets.bucket(b) == b  # a bucket is its own bucket
        if n > 4:
            assert 4 * b < 5 * n  # below 1.25 n: a bucket is at most 1.25 times the one below
    assert sorted(set(seen[1:])) == documented_buckets(seen[-1])  # every bucket, none other


def test_bucket_takes_numpy_and_python_integers_alike():
    import numpy as np

    assert buckets.bucket(np.int64(13)) == buckets.bucket(13) == 14
    assert isinstance(buckets.bucket(np.int32(13)), int)
