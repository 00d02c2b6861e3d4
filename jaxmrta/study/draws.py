"""JAX's random permutations in NumPy, bit for bit: a study's deployments without JAX.

A study's deployments are defined by :func:`jaxmrta.evaluation.sample_deployments` (the kernels'
``jax.random`` draws: trial ``t`` from ``fold_in(key, t)``).  Drawing them needs no device
and no compile, so the study's main process computes the same numbers here, in NumPy,
and never imports JAX for them: JAX's default generator, Threefry-2x32 with 20 rounds
(Salmon et al., "Parallel random numbers: as easy as 1, 2, 3", SC 2011), in its
*partitionable* form (``jax_threefry_partitionable``, JAX's default), and the functions of
``jax.random`` the draws use:

* ``key(seed)`` is the pair ``(0, seed mod 2^32)`` (JAX's 32-bit integers, the package's
  setting, keep the seed's low 32 bits);
* ``fold_in(k, d)`` hashes the counter pair ``(0, d)`` under ``k``;
* ``split(k, n)`` hashes the counters ``(0, i)``, ``i < n``: key ``i`` is output pair ``i``;
* ``bits(k, n)`` (32-bit random bits) hashes the counters ``(0, i)`` and xors the pair;
* ``permutation(k, x)`` sorts ``x`` by fresh random bits (stably), ``ceil(3 ln n / ln
  (2^32 - 1))`` times, each round with the second key of ``split(k, 2)``, the first one
  carried on.

``tests/test_study_draws.py`` checks every function against ``jax.random`` and
:func:`draw_deployments` against :func:`~jaxmrta.evaluation.sample_deployments`.  Keys are
``uint32[2]``; every function here is pure.
"""

from __future__ import annotations

import math

import numpy as np

_ROTATIONS = ((13, 15, 26, 6), (17, 29, 16, 24))
_PARITY = np.uint32(0x1BD11BDA)


def _rotl(v: np.ndarray, r: int) -> np.ndarray:
    return (v << np.uint32(r)) | (v >> np.uint32(32 - r))


def threefry2x32(key: np.ndarray, x0: np.ndarray, x1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Threefry-2x32, 20 rounds: the counter pairs ``(x0, x1)`` (``uint32[...]``) hashed under
    ``key`` (``uint32[..., 2]``, broadcast against the counters' leading axes), as JAX's
    ``threefry2x32_p`` computes them."""
    key = np.asarray(key, np.uint32)
    x0, x1 = np.asarray(x0, np.uint32), np.asarray(x1, np.uint32)
    extra = (1,) * (x0.ndim - key.ndim + 1)
    k0, k1 = key[..., 0].reshape(key.shape[:-1] + extra), key[..., 1].reshape(key.shape[:-1] + extra)
    ks = (k0, k1, k0 ^ k1 ^ _PARITY)
    with np.errstate(over="ignore"):
        a, b = x0 + ks[0], x1 + ks[1]
        for i in range(5):
            for r in _ROTATIONS[i % 2]:
                a = a + b
                b = _rotl(b, r) ^ a
            a = a + ks[(i + 1) % 3]
            b = b + ks[(i + 2) % 3] + np.uint32(i + 1)
    return a, b


def key(seed: int) -> np.ndarray:
    """``jax.random.key(seed)``'s data: ``uint32[2]``."""
    return np.array([0, seed & 0xFFFFFFFF], np.uint32)


def fold_in(k: np.ndarray, data) -> np.ndarray:
    """``jax.random.fold_in(k, data)``: ``uint32[2]``, or ``uint32[D, 2]`` for ``D`` data
    (one key folded with each)."""
    d = np.asarray(data, np.int64) & 0xFFFFFFFF
    a, b = threefry2x32(k, np.zeros(d.shape, np.uint32), d.astype(np.uint32))
    return np.stack([a, b], axis=-1)


def split(k: np.ndarray, n: int = 2) -> np.ndarray:
    """``jax.random.split(k, n)``: ``uint32[..., n, 2]`` for keys ``uint32[..., 2]``."""
    count = np.zeros(np.shape(k)[:-1] + (n,), np.uint32)
    a, b = threefry2x32(k, count, count + np.arange(n, dtype=np.uint32))
    return np.stack([a, b], axis=-1)


def bits(k: np.ndarray, n: int) -> np.ndarray:
    """``jax.random.bits(k, (n,), uint32)``: ``uint32[..., n]`` for keys ``uint32[..., 2]``."""
    count = np.zeros(np.shape(k)[:-1] + (n,), np.uint32)
    a, b = threefry2x32(k, count, count + np.arange(n, dtype=np.uint32))
    return a ^ b


def permutation(k: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``jax.random.permutation(k, x)`` of a 1-D array: ``[..., n]``, one permutation per key
    of ``k`` (``uint32[..., 2]``)."""
    x = np.asarray(x)
    out = np.broadcast_to(x, np.shape(k)[:-1] + x.shape)
    rounds = math.ceil(3 * math.log(max(1, x.size)) / math.log(np.iinfo(np.uint32).max))
    for _ in range(rounds):
        pair = split(k)
        k, sub = pair[..., 0, :], pair[..., 1, :]
        out = np.take_along_axis(out, np.argsort(bits(sub, x.size), axis=-1, kind="stable"), -1)
    return np.array(out)


def draw_deployments(k: np.ndarray, candidates: np.ndarray, n_robots: int, batch: int, *,
                     disjoint: bool = True, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`jaxmrta.evaluation.sample_deployments`'s ``(starts, goals)``, ``int32[B, N]``, for
    the vertices ``candidates`` (the roadmap's largest connected component)."""
    keys = fold_in(k, first + np.arange(batch))
    if disjoint:
        perm = permutation(keys, candidates)
        return (perm[:, :n_robots].astype(np.int32),
                perm[:, n_robots:2 * n_robots].astype(np.int32))
    pair = split(keys)
    return (permutation(pair[:, 0], candidates)[:, :n_robots].astype(np.int32),
            permutation(pair[:, 1], candidates)[:, :n_robots].astype(np.int32))


def redraw_starts(k: np.ndarray, candidates: np.ndarray, goals: np.ndarray, n_robots: int,
                  trials, *, disjoint: bool) -> np.ndarray:
    """New starts ``int32[len(trials), N]`` of the trials ``trials`` at one attempt
    (:mod:`jaxmrta.study.deployments`): trial ``t`` permutes ``candidates`` with
    ``fold_in(k, t)``, moves its goals ``goals[t]`` behind (stably) when ``disjoint``, keeps
    the first ``N``."""
    trials = np.asarray(trials, np.int64)
    perm = permutation(fold_in(k, trials), candidates)
    if disjoint:
        taken = (perm[:, :, None] == np.asarray(goals)[trials][:, None, :]).any(axis=2)
        perm = np.take_along_axis(perm, np.argsort(taken, axis=1, kind="stable"), 1)
    return perm[:, :n_robots].astype(np.int32)
