"""The study's NumPy draws (jaxmrta.study.draws) against jax.random and the kernels'
sample_deployments, bit for bit."""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxmrta.evaluation import sample_deployments
from jaxmrta.inputs.roadmap import grid, largest_component
from jaxmrta.inputs.specs import parse_spec
from jaxmrta.limits import SEED_RANGE
from jaxmrta.study import draws

MAPS = os.path.join(os.path.dirname(__file__), "..", "experiments", "maps")
SEEDS = (0, 1, 12345, 2**31 - 1, 2**31, -5, 2**40 + 7, *SEED_RANGE)


def _data(k):
    return np.asarray(jax.random.key_data(k))


@pytest.mark.parametrize("seed", SEEDS)
def test_keys_folds_splits_and_bits_are_jax_random_s(seed):
    k, mine = jax.random.key(seed), draws.key(seed)
    assert (_data(k) == mine).all()
    for d in (0, 5, 2**31 + 3, 2**32 - 1):
        assert (_data(jax.random.fold_in(k, d)) == draws.fold_in(mine, d)).all()
    assert (_data(jax.random.split(k, 3)) == draws.split(mine, 3)).all()
    assert (np.asarray(jax.random.bits(k, (9,), jnp.uint32)) == draws.bits(mine, 9)).all()
    # Batched: one row per key.
    folded = draws.fold_in(mine, np.arange(4))
    assert (folded[2] == draws.fold_in(mine, 2)).all()
    assert (draws.bits(folded, 9)[3] == draws.bits(folded[3], 9)).all()


@pytest.mark.parametrize("n", [1, 2, 10, 1000, 6000])
def test_permutations_are_jax_random_s(n):
    x = np.arange(n) * 3 + 1
    for seed in (0, 7):
        k = jax.random.fold_in(jax.random.key(seed), n)
        assert (np.asarray(jax.random.permutation(k, jnp.asarray(x)))
                == draws.permutation(draws.fold_in(draws.key(seed), n), x)).all()


@pytest.mark.parametrize("disjoint, first", [(True, 0), (False, 3)])
def test_deployments_are_sample_deployments_s(disjoint, first):
    rm = parse_spec(f"movingai:{MAPS}/random-32-32-10.map")  # obstacles: candidates are a subset
    key = jax.random.fold_in(jax.random.key(11), 20)
    starts, goals = sample_deployments(key, rm, 20, 7, disjoint=disjoint, first=first)
    mine = draws.draw_deployments(_data(key), largest_component(rm), 20, 7, disjoint=disjoint,
                                  first=first)
    assert mine[0].dtype == np.int32 and mine[1].dtype == np.int32
    assert (np.asarray(starts) == mine[0]).all() and (np.asarray(goals) == mine[1]).all()


def test_redrawn_starts_are_the_jax_definition_s():
    """The decentralized re-draw: a permutation per trial with the trial's goals moved behind
    (stably), first N kept; only the trials asked for, each as drawn alone."""
    rm = grid(8, 8)
    candidates = largest_component(rm)
    key = jax.random.key(3)
    goals = np.asarray(sample_deployments(key, rm, 10, 6)[1])

    def one(t, g):
        perm = jax.random.permutation(jax.random.fold_in(key, t), jnp.asarray(candidates))
        taken = (perm[:, None] == g[None, :]).any(axis=1)
        return perm[jnp.argsort(taken, stable=True)][:10]

    want = np.asarray(jax.vmap(one)(jnp.arange(6), jnp.asarray(goals)))
    trials = np.array([1, 4, 5])
    got = draws.redraw_starts(_data(key), candidates, goals, 10, trials, disjoint=True)
    assert (got == want[trials]).all()
    assert not any(np.isin(got[i], goals[t]).any() for i, t in enumerate(trials))


def test_drawing_a_studys_deployments_imports_no_jax():
    """A fresh interpreter loads a study config and draws its deployments, random and
    re-drawn for connectivity, without importing JAX."""
    code = (
        "import sys\n"
        "from jaxmrta.study import config_from_dict, sample_group\n"
        "cfg = config_from_dict(dict(name='d', trials=5, roadmaps=['grid:10x10'], robots=[8],\n"
        "    methods=['mdta+gm', 'dec-mdta+gm'], rcom=[2]))\n"
        "starts, goals, resamples = sample_group(cfg, cfg.roadmap('grid:10x10'), 8)\n"
        "assert resamples.sum() > 0, resamples\n"
        "print(sorted(m for m in sys.modules if m == 'jax' or m.startswith('jax.')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
