"""Deployments of a study group: goals drawn once, robots re-deployed until they can talk.

Trial ``t`` of a group (roadmap, N) first draws its deployment with
:func:`jaxmrta.evaluation.sample_deployments` from ``fold_in(base, 0)`` at index ``t``, where
``base = fold_in(key(seed), N)``: trial ``t`` is the same whatever ``trials``, chunk or executor, and every method
and radius of the group shares it.  A centralized study keeps attempt 0.

A decentralized study needs the robots' communication graph connected (Section 6.2: "the
robots are re-deployed until the communication network is connected").  The thesis keeps the
goals and re-deploys only the robots, and so does :func:`sample_group`: attempt ``a >= 1`` of
trial ``t`` draws new starts only, from ``fold_in(fold_in(fold_in(base, REDRAW), a), t)``, as
``N`` distinct vertices of the roadmap's largest connected component that are not goals of
the trial (with ``disjoint = false``: any distinct vertices, as the first draw allows).  A
trial's starts therefore depend only on (seed, N, t, attempt): replayable alone.
``resamples`` counts the attempts a trial needed beyond the first.

A roadmap with scenario files (the config's ``scenarios``) takes its trials from them instead
(:mod:`jaxmrta.study.scenarios`), never re-deployed.

The draws are ``jax.random``'s, computed in NumPy bit for bit (:mod:`jaxmrta.study.draws`):
drawing a study's deployments imports no JAX.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..inputs.roadmap import Roadmap
from .config import StudyConfig

#: Deployments drawn per trial at most before a study gives up on a connected one.
MAX_ATTEMPTS = 10_000

#: Folded into the group key to separate the re-drawn starts' keys from the first draws'.
REDRAW = 0x5EED


def communication_connected(coords: np.ndarray, starts: np.ndarray, rcom: float) -> bool:
    """Whether robots at ``starts`` form a connected communication graph.

    Robots ``i`` and ``k`` communicate when the Euclidean distance between their vertices'
    coordinates is at most ``rcom`` (Section 5.1); CBAA needs this graph connected.  The rule
    is the decentralized simulation's own (:func:`jaxmrta.decentral.comm.neighbourhoods`), so a
    deployment accepted here is one CBAA accepts.
    """
    from ..decentral.comm import components, neighbourhoods

    starts = np.asarray(starts)
    neighbours = neighbourhoods(coords, starts, np.ones(len(starts), dtype=bool), rcom)
    return len(components(neighbours)) == 1


def sample_group(config: StudyConfig, roadmap: Roadmap, n_robots: int, spec: str | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deployments of one group: ``starts, goals: int32[T, N]`` and ``resamples: int[T]``.

    ``spec``: the roadmap's spec; when the config gives it scenario files, trial ``k`` is the
    ``k``-th file's first ``N`` agents (:func:`jaxmrta.study.scenarios.deployments`).

    Goals (and the first starts) are ``sample_deployments(fold_in(base, 0), ...)[t]``; a decentralized
    study re-draws only the starts of each trial whose communication graph is not connected at
    :attr:`StudyConfig.resample_rcom` (see the module docstring).  Computed by
    :mod:`jaxmrta.study.draws`, without JAX.
    """
    from ..inputs.roadmap import placement_candidates
    from . import draws

    T = config.trials
    if spec in config.scenarios:
        from .scenarios import deployments

        starts, goals = deployments(spec, config.scenarios[spec], n_robots, T)
        return starts, goals, np.zeros(T, np.int64)
    candidates = placement_candidates(roadmap, n_robots, config.disjoint)
    base = draws.fold_in(draws.key(config.seed), n_robots)
    starts, goals = draws.draw_deployments(draws.fold_in(base, 0), candidates, n_robots, T,
                                           disjoint=config.disjoint)
    resamples = np.zeros(T, np.int64)
    R = config.resample_rcom
    if R is None:
        return starts, goals, resamples
    redraw_key = draws.fold_in(base, REDRAW)
    todo = np.arange(T)
    for attempt in range(MAX_ATTEMPTS):
        if attempt:
            starts[todo] = draws.redraw_starts(draws.fold_in(redraw_key, attempt), candidates,
                                               goals, n_robots, todo, disjoint=config.disjoint)
            resamples[todo] = attempt
        ok = np.array([communication_connected(roadmap.coords, starts[t], R) for t in todo], bool)
        todo = todo[~ok]
        if todo.size == 0:
            return starts, goals, resamples
    raise ConfigError(
        f"no connected deployment of {n_robots} robots at R_com = {R} found in "
        f"{MAX_ATTEMPTS} draws for trial {int(todo[0])}: use a larger radius or more robots")
