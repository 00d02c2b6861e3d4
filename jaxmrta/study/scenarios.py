"""Scenario files as a study's trials: the MovingAI MAPF benchmark's way of fixing instances.

A study config's ``scenarios`` key names MovingAI ``.scen`` files by glob patterns, relative to
the config file's folder::

    scenarios = ["maps/random-32-32-10-random-*.scen"]          # for every roadmap, or
    scenarios = {"movingai:maps/random-32-32-10.map" = ["maps/random-32-32-10-random-*.scen"]}

The list form applies to every roadmap of the study; the table form to the roadmaps it names
(as ``roadmaps`` writes them), the others keeping random deployments.  The files a roadmap's
patterns match are sorted by file name, the numbers in names compared as numbers
(``random-2.scen`` before ``random-10.scen``, as the benchmark numbers its 25 files); trial
``k`` of a group (roadmap, N) is the ``k``-th file's first ``N`` agents, read by
:func:`jaxmrta.inputs.scenario.read_scenario` on the roadmap's cells
(:func:`jaxmrta.inputs.specs.parse_grid_spec`), exactly as ``jaxmrta instance --roadmap SPEC --scen
FILE --robots N`` reads them.  ``trials`` defaults to the number of files (the fewest,
when the roadmaps' counts differ) and may not exceed it.

Everything is checked when the config loads, before any work: a pattern that matches no file,
two matched files of one name, a file whose lines name another map (the map column's file name
against a ``movingai:`` roadmap's; for a ``grid:`` or ``json:`` roadmap only the width and
height can be compared), a file with fewer agents than the largest N, a cell off the map or
blocked, an instance :func:`jaxmrta.inputs.instance.make_instance` refuses: each is one
:class:`~jaxmrta.errors.ConfigError` line naming the file.  A file's content digest (SHA-256)
is taken at load; the config hash of every run of a scenario roadmap includes the ordered
``(file name, digest)`` list, so a changed, added or removed file gives new hashes.  The
robots of a scenario trial are never re-deployed (a decentralized study's connectivity rule of
:mod:`jaxmrta.study.deployments` applies to random deployments only): the file fixes the
instance.
"""

from __future__ import annotations

import glob
import hashlib
import os
import re

import numpy as np

from ..errors import ConfigError, JaxmrtaError

#: Parsed scenario agents by (path, digest): ``(starts, goals)`` of the first agents read.
_AGENTS: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}


def digest(path: str) -> str:
    """The first 16 hex digits of the SHA-256 of a file's bytes."""
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()[:16]


def match(patterns, base_dir: str | None, where: str) -> tuple[str, ...]:
    """The files matched by ``patterns`` (globs, relative ones from ``base_dir``), sorted by
    file name (:func:`name_order`); :class:`ConfigError` for a pattern matching nothing or two
    files of one name."""
    found: dict[str, str] = {}
    for pattern in patterns:
        full = pattern if base_dir is None or os.path.isabs(pattern) else os.path.join(base_dir, pattern)
        hits = [p for p in glob.glob(full) if os.path.isfile(p)]
        if not hits:
            raise ConfigError(f"{where}: 'scenarios' pattern {pattern!r} matches no file "
                              f"(looked for {full!r})")
        for p in hits:
            p = os.path.abspath(p)
            name = os.path.basename(p)
            if found.get(name, p) != p:
                raise ConfigError(f"{where}: 'scenarios' matches two files named {name!r}: "
                                  f"{found[name]!r} and {p!r} (trials follow file names)")
            found[name] = p
    return tuple(found[name] for name in sorted(found, key=name_order))


def name_order(name: str) -> tuple:
    """A file name's sort key: its runs of digits compared as numbers, the rest as text
    (``re.split`` puts text at even and digits at odd positions, so keys compare)."""
    return tuple(int(t) if k % 2 else t for k, t in enumerate(re.split(r"(\d+)", name))), name


def check_trials(trials: int, files_by_spec: dict, what: str = "'trials'") -> int:
    """``trials`` when no roadmap has fewer scenario files; :class:`ConfigError` otherwise."""
    for spec, files in files_by_spec.items():
        if trials > len(files):
            raise ConfigError(f"{what} = {trials} is more than the {len(files)} scenario files "
                              f"of {spec}")
    return trials


def match_files(value, raw_roadmaps, specs, base_dir: str | None, where: str
                ) -> dict[str, tuple[str, ...]]:
    """``{roadmap spec: matched files}`` (:func:`match`) of the ``scenarios`` key ``value``,
    for the roadmaps ``specs`` that the config wrote as ``raw_roadmaps``."""
    raw = raw_roadmaps if isinstance(raw_roadmaps, list) else [raw_roadmaps]
    by_spec = patterns_by_roadmap(value, raw, specs, where)
    return {spec: match(p, base_dir, where) for spec, p in by_spec.items()}


def patterns_by_roadmap(value, raw_roadmaps, specs, where: str) -> dict[str, list[str]]:
    """``{resolved roadmap spec: patterns}`` from the ``scenarios`` key: a list for every
    roadmap, or a table keyed by roadmaps as ``roadmaps`` writes them."""
    def strings(v, what):
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not v or not all(isinstance(p, str) and p for p in v):
            raise ConfigError(f"{where}: {what} must be a non-empty list of glob patterns")
        return v

    if isinstance(value, dict):
        out = {}
        for key, v in value.items():
            if key not in raw_roadmaps:
                raise ConfigError(f"{where}: 'scenarios' names roadmap {key!r}, which "
                                  f"'roadmaps' does not list")
            out[specs[raw_roadmaps.index(key)]] = strings(v, f"'scenarios' of {key!r}")
        if not out:
            raise ConfigError(f"{where}: 'scenarios' is an empty table")
        return out
    patterns = strings(value, "'scenarios'")
    return {spec: list(patterns) for spec in specs}


def map_names(path: str) -> set[str]:
    """The file names in the map column of a scenario's agent lines."""
    from ..inputs.scenario import _agents

    return {os.path.basename(fields[1].strip()) for _, fields in _agents(path)}


def load(spec: str, files, robots, roadmap, where: str) -> tuple[tuple[str, str], ...]:
    """Check the scenario files of one roadmap for every N of ``robots`` and keep their
    agents; returns ``((path, digest), ...)`` in trial order (module docstring)."""
    from ..inputs.instance import make_instance
    from ..inputs.scenario import read_scenario
    from ..inputs.specs import parse_grid_spec

    kind, _, arg = spec.partition(":")
    try:
        cells = parse_grid_spec(spec)
    except JaxmrtaError as err:
        raise ConfigError(f"{where}: 'scenarios' need a roadmap of grid cells: {err}") from None
    out = []
    for path in files:
        name = os.path.basename(path)
        try:
            if kind == "movingai":
                names = map_names(path) - {os.path.basename(arg)}
                if names:
                    raise ConfigError(f"{path}: a scenario for map {sorted(names)[0]!r}, not "
                                      f"for {os.path.basename(arg)!r}")
            key = (path, digest(path))
            starts, goals = read_scenario(path, cells, max(robots))
            for N in robots:
                make_instance(roadmap, starts[:N], goals[:N])
        except OSError as err:
            raise ConfigError(f"{where}: cannot read scenario {path!r}: {err.strerror}") from None
        except JaxmrtaError as err:
            text = str(err)
            raise ConfigError(f"{where}: 'scenarios': {text if name in text else f'{path}: {text}'}"
                              ) from None
        _AGENTS[key] = (starts, goals)
        out.append(key)
    return tuple(out)


def deployments(spec: str, files, n_robots: int, trials: int) -> tuple[np.ndarray, np.ndarray]:
    """``starts, goals: int32[T, N]``: trial ``k`` is the ``k``-th file's first ``N`` agents
    (``files``: ``((path, digest), ...)`` of roadmap ``spec`` as :func:`load` gave them).  A
    file no longer holding the content it had at load is a :class:`ConfigError`."""
    from ..inputs.scenario import read_scenario
    from ..inputs.specs import parse_grid_spec

    starts, goals = [], []
    for path, want in files[:trials]:
        try:
            have = digest(path)
        except OSError as err:
            raise ConfigError(f"cannot read scenario {path!r}: {err.strerror}") from None
        if have != want:
            raise ConfigError(f"scenario {path!r} changed since the study config was loaded")
        if len(_AGENTS.get((path, want), ((),))[0]) < n_robots:  # loaded in another process
            _AGENTS[(path, want)] = read_scenario(path, parse_grid_spec(spec), n_robots)
        s, g = _AGENTS[(path, want)]
        starts.append(s[:n_robots])
        goals.append(g[:n_robots])
    return np.asarray(starts, np.int32), np.asarray(goals, np.int32)
