"""Study configurations: one TOML file per Monte-Carlo study (``experiments/fig6_*.toml``).

A study runs every method on the same deployments for each *group* (roadmap, N), and the
decentralized methods (the registry's ``kind``) once per communication radius ``R_com``::

    name = "fig6_3"
    figures = ["fig6_3"]         # figure layouts, see jaxmrta.study.figures (optional)
    trials = 500
    seed = 0
    semantics = "vanish"         # or "stay"
    roadmaps = ["grid:10x10"]    # jaxmrta.inputs.specs.parse_spec strings
    robots = [30]                # N values
    methods = ["mdta", "mdta+gm", "mcta+gm"]
    rcom = [4]                   # needed iff a dec- method is listed
    time_limit = 60              # seconds per solve (optional)
    disjoint = true              # no goal on a start vertex (sample_deployments' default)
    chunk = 8                    # trials claimed at once (optional; default 2 x workers)
    solver = "jaxmrta.solve:solve"     # a registered solve function (optional, see below)
    connect_rcom = 4             # radius the deployments must be connected at (optional)
    scenarios = ["maps/random-32-32-10-random-*.scen"]  # MovingAI scenarios as trials (optional)
    keep_plans = false           # store every run's plan (compressed) for `report --plans`
    [options."mcta+gm"]          # keyword options of one method (optional), as solve() takes
    formulation = "adjacency"    # them: each must be one the method accepts

A method may be listed several times under labels ``METHOD@TAG``, each with its own options
table (``methods = ["mdta+gm", "mdta+gm@makespan"]`` and ``[options."mdta+gm@makespan"]``):
the label is the rows' ``method`` (:mod:`jaxmrta.study.variants`).

``scenarios`` replaces the random deployments by MovingAI scenario files: trial ``k`` is the
``k``-th file (sorted by name, numbers in names as numbers) and its first N agents, ``trials`` defaults to the number of
files and may not exceed it; a list applies to every roadmap, a table ``{roadmap = [globs]}``
to the roadmaps it names (:mod:`jaxmrta.study.scenarios`).  ``keep_plans = true`` stores each
run's assignment and paths in the store, compressed (:mod:`jaxmrta.study.plans`), for
``jaxmrta report DB --plans DIR``; it changes no config hash (rows stored without plans stay
so: run the study under a new name to keep them).

Everything is checked when the config loads, and a bad value is a one-line
:class:`~jaxmrta.errors.ConfigError` naming the key: numbers must be finite, ``robots`` and
``rcom`` must not repeat, ``name`` starts with a letter or digit (the results go to
``results/NAME``, never elsewhere), and ``solver`` must be registered: ``jaxmrta.solve:solve``,
or a ``module:attribute`` listed in :data:`SOLVERS_ENV` (comma-separated) or added with
:func:`register_solver` -- a config file alone never makes the runner import other code.

Every row of the store carries a *config hash*: a digest of everything that determines it
apart from the method's name or label and the trial index (roadmap geometry, N, seed,
semantics, deployment rule, the connectivity radius, R_com, the method's options, time limit,
solver, and for a roadmap with scenarios each file's name and content digest, in trial order).  Changing
``trials``, adding N values or methods keeps the finished rows; changing anything else gives
new hashes, so old rows are never mixed with new ones.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tomllib

from ..errors import ConfigError, JaxmrtaError, SemanticsError
from ..inputs.roadmap import Roadmap
from ..inputs.specs import parse_spec
from ..limits import MAX_PLACEMENTS, MAX_TRIALS, SEED_RANGE, check_int
from ..methods.registry import METHODS
from ..semantics import Semantics
from . import scenarios, variants
from .scenarios import check_trials as check_scenario_trials
from .variants import is_decentralized as is_decentralized

#: Bump when the meaning of a stored row changes.
SCHEMA_VERSION = 1

#: Methods known to the study runner: jaxmrta.solve's registry, in its order, split by kind.
CENTRALIZED = tuple(m for m, e in METHODS.items() if not e.decentralized)
DECENTRALIZED = tuple(m for m, e in METHODS.items() if e.decentralized)

#: Figure layouts (jaxmrta.study.figures): named after the thesis figures they redraw, and
#: ``"scaling"``, the multi-agent path-finding papers' measures against N.
FIGURES = ("fig6_2", "fig6_3", "fig6_4", "fig6_5", "fig6_6", "fig6_7", "scaling")

#: The default solve function (its name is part of every config hash).
DEFAULT_SOLVER = "jaxmrta.solve:solve"
#: Environment variable naming further solve functions a config may use, comma-separated.
SOLVERS_ENV = "JAXMRTA_STUDY_SOLVERS"
_SOLVERS: set[str] = {DEFAULT_SOLVER}


def register_solver(path: str) -> None:
    """Allow study configs to name the solve function ``"module:attribute"``."""
    _SOLVERS.add(path)


def check_solver(path: str) -> str:
    """``path`` when it names a registered solve function; :class:`ConfigError` otherwise."""
    known = _SOLVERS | {p.strip() for p in os.environ.get(SOLVERS_ENV, "").split(",") if p.strip()}
    if path not in known:
        raise ConfigError(f"'solver' {path!r} is not a registered solve function (known: "
                          f"{', '.join(sorted(known))}; see {SOLVERS_ENV})")
    return path


_KEYS = {
    "name", "description", "figures", "trials", "seed", "semantics", "roadmaps", "robots",
    "methods", "rcom", "time_limit", "disjoint", "chunk", "solver", "options", "connect_rcom",
    "scenarios", "keep_plans",
}


@dataclasses.dataclass(frozen=True)
class Run:
    """One method at one radius within a group: the unit a config hash names."""

    #: The label the rows carry: a registered method, or a variant ``METHOD@TAG`` of one.
    method: str
    rcom: float | None
    config_hash: str
    options: tuple[tuple[str, object], ...] = ()

    @property
    def base(self) -> str:
        """The registered method the run solves with (:func:`jaxmrta.study.variants.registered`)."""
        return variants.registered(self.method)


@dataclasses.dataclass(frozen=True)
class Group:
    """A roadmap and a robot count: the deployments every run of the group shares."""

    roadmap_spec: str
    n_robots: int
    runs: tuple[Run, ...]


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    """A parsed, validated study (see the module docstring for the TOML keys)."""

    name: str
    trials: int
    seed: int
    semantics: Semantics
    roadmaps: tuple[str, ...]
    robots: tuple[int, ...]
    methods: tuple[str, ...]
    rcom: tuple[float, ...] = ()
    time_limit: float | None = None
    disjoint: bool = True
    chunk: int | None = None
    solver: str = DEFAULT_SOLVER
    options: dict = dataclasses.field(default_factory=dict)
    figures: tuple[str, ...] = ()
    description: str = ""
    connect_rcom: float | None = None
    #: ``{roadmap spec: ((scenario path, content digest), ...)}`` in trial order.
    scenarios: dict = dataclasses.field(default_factory=dict)
    keep_plans: bool = False

    @property
    def decentralized(self) -> bool:
        """Whether any of the study's methods is decentralized (it is then run per ``R_com``)."""
        return any(is_decentralized(m) for m in self.methods)

    @property
    def resample_rcom(self) -> float | None:
        """Radius at which deployments must have a connected communication graph.

        Section 6.2 re-deploys the robots (the goals stay) while their communication graph
        is not connected (:mod:`jaxmrta.study.deployments`).  All radii of a study share one
        set of deployments (the thesis compares them so), hence the smallest radius: connected
        there means connected at every larger one.  ``None`` for a centralized study (nothing is re-sampled).
        """
        if self.connect_rcom is not None:
            return self.connect_rcom
        return min(self.rcom) if self.decentralized else None

    def with_trials(self, trials: int, what: str = "trials") -> StudyConfig:
        """This config with ``trials`` trials (the CLI's ``--trials``), checked as the config's own:
        :class:`ConfigError` naming ``what`` when it is out of range or exceeds a roadmap's
        scenario files."""
        check_trials(trials, self.robots, what)
        check_scenario_trials(trials, self.scenarios, what)
        return dataclasses.replace(self, trials=trials)

    def scenario(self, spec: str, trial: int) -> str | None:
        """The file name of trial ``trial``'s scenario on roadmap ``spec``, or ``None`` for a
        random deployment."""
        files = self.scenarios.get(spec)
        return os.path.basename(files[trial][0]) if files else None

    def roadmap(self, spec: str) -> Roadmap:
        """The :class:`Roadmap` of roadmap spec ``spec``, parsed once per process and kept."""
        return _roadmap(spec)

    def groups(self) -> list[Group]:
        """The study's groups in run order, each with its runs and their config hashes."""
        out = []
        for spec in self.roadmaps:
            geometry = roadmap_digest(self.roadmap(spec))
            for N in self.robots:
                runs = []
                for method in self.methods:
                    radii = self.rcom if is_decentralized(method) else (None,)
                    opts = tuple(sorted(variants.effective(method, self.options.get(method, {}))
                                        .items()))
                    for R in radii:
                        key = {
                            "v": SCHEMA_VERSION, "roadmap": geometry, "n_robots": N,
                            "seed": self.seed, "semantics": self.semantics,
                            "disjoint": self.disjoint, "connect_rcom": self.resample_rcom,
                            "rcom": R, "options": variants.hashed(opts),
                            "time_limit": self.time_limit, "solver": self.solver,
                        }
                        if spec in self.scenarios:
                            key["scenarios"] = [[os.path.basename(p), d]
                                                for p, d in self.scenarios[spec]]
                        elif self.resample_rcom is not None:
                            key["redraw"] = "starts"  # jaxmrta.study.deployments
                        digest = hashlib.sha256(
                            json.dumps(key, sort_keys=True, default=str).encode()
                        ).hexdigest()[:16]
                        runs.append(Run(method, R, digest, opts))
                out.append(Group(spec, N, tuple(runs)))
        return out

    def to_json(self) -> dict:
        """The config as a JSON-ready dict (its fields, tuples as lists), as the store keeps it."""
        d = dataclasses.asdict(self)
        for k in ("roadmaps", "robots", "methods", "rcom", "figures"):
            d[k] = list(d[k])
        d["scenarios"] = {spec: [list(f) for f in files] for spec, files in d["scenarios"].items()}
        return d


_ROADMAPS: dict[str, Roadmap] = {}


def roadmap_digest(roadmap: Roadmap) -> str:
    """The first 16 hex digits of the SHA-256 of a roadmap's coordinates and edges."""
    return hashlib.sha256(roadmap.coords.tobytes() + roadmap.edges.tobytes()).hexdigest()[:16]


def _roadmap(spec: str) -> Roadmap:
    if spec not in _ROADMAPS:
        _ROADMAPS[spec] = parse_spec(spec)
    return _ROADMAPS[spec]


def check_trials(trials, robots, what: str = "'trials'") -> int:
    """``trials`` when it is an integer from 1 to :data:`~jaxmrta.limits.MAX_TRIALS` whose
    product with the largest N stays within :data:`~jaxmrta.limits.MAX_PLACEMENTS` (every
    trial's deployment is drawn at once); :class:`ConfigError` otherwise."""
    check_int(trials, what, 1, MAX_TRIALS, ConfigError)
    if trials * max(robots, default=1) > MAX_PLACEMENTS:
        raise ConfigError(f"{what} = {trials:,} with N = {max(robots)} draws "
                          f"{trials * max(robots):,} robot placements per group, above the "
                          f"limit of {MAX_PLACEMENTS:,}: run fewer trials")
    return trials


def _list(data, key, kind, where):
    value = data[key]
    if isinstance(value, kind) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where}: {key!r} must be a non-empty list")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, kind):
            raise ConfigError(f"{where}: {key!r} holds {v!r}, expected {_kind_name(kind)}")
    return value


def _kind_name(kind) -> str:
    if kind is str:
        return "strings"
    if kind is int:
        return "integers"
    return "numbers"


def _integer(key: str, default, low: int = 0, high: int = SEED_RANGE[1]):
    """A validator of an integer key in ``[low, high]`` (:func:`jaxmrta.limits.check_int`;
    ``default`` when absent; a ``None`` default stays ``None``)."""

    def check(data, where, got):
        value = data.get(key, default)
        if value is None and default is None:
            return None
        return check_int(value, f"{where}: {key!r}", low, high, ConfigError)

    return check


def _positive(key: str, what: str):
    """A validator of an optional positive finite number (``what`` names it in the error)."""

    def check(data, where, got):
        value = data.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)
                                  or not math.isfinite(value) or value <= 0):
            raise ConfigError(f"{where}: {key!r} must be a positive finite {what}, "
                              f"got {value!r}")
        return None if value is None else float(value)

    return check


def _name(data, where, got) -> str:
    name = data["name"]
    if (not isinstance(name, str) or not name or not name[0].isalnum()
            or not all(c.isalnum() or c in "._-" for c in name)):
        raise ConfigError(f"{where}: 'name' must be letters, digits, '.', '_' or '-', starting "
                          f"with a letter or digit, got {name!r}")
    return name


def _semantics(data, where, got) -> Semantics:
    try:
        return Semantics.parse(data.get("semantics", "vanish"))
    except SemanticsError as err:
        raise ConfigError(f"{where}: 'semantics': {err}") from None


def _roadmaps(data, where, got) -> tuple[str, ...]:
    """The roadmap specs; relative ``movingai:`` and ``json:`` paths taken from ``base_dir``."""
    roadmaps = _list(data, "roadmaps", str, where)
    base_dir = got["base_dir"]
    if base_dir is None:
        return tuple(roadmaps)
    fixed = []
    for spec in roadmaps:
        kind, sep, arg = spec.partition(":")
        if kind in ("movingai", "json") and arg and not os.path.isabs(arg):
            spec = f"{kind}{sep}{os.path.join(base_dir, arg)}"
        fixed.append(spec)
    return tuple(fixed)


def _scenarios(data, where, got) -> dict:
    """``{roadmap spec: matched files}`` (:func:`jaxmrta.study.scenarios.match_files`); their
    agents are checked once ``robots`` and the roadmaps are known (:func:`config_from_dict`)."""
    if "scenarios" not in data:
        return {}
    return scenarios.match_files(data["scenarios"], data["roadmaps"], got["roadmaps"],
                                 got["base_dir"], where)


def _trials(data, where, got) -> int:
    """``trials``: default 100, or the number of scenario files (the fewest of any roadmap)."""
    counts = [len(files) for files in got["scenarios"].values()]
    trials = check_int(data.get("trials", min(counts, default=100)), f"{where}: 'trials'", 1,
                       MAX_TRIALS, ConfigError)
    return check_scenario_trials(trials, got["scenarios"], f"{where}: 'trials'")


def _keep_plans(data, where, got) -> bool:
    keep = data.get("keep_plans", False)
    if not isinstance(keep, bool):
        raise ConfigError(f"{where}: 'keep_plans' must be true or false")
    return keep


def _robots(data, where, got) -> tuple[int, ...]:
    robots = _list(data, "robots", int, where)
    if any(n < 1 for n in robots):
        raise ConfigError(f"{where}: 'robots' must be positive integers, got {robots}")
    if len(set(robots)) != len(robots):
        raise ConfigError(f"{where}: 'robots' lists a robot count twice: {robots}")
    check_trials(got["trials"], robots, f"{where}: 'trials'")
    return tuple(robots)


def _methods(data, where, got) -> tuple[str, ...]:
    return variants.check_methods(_list(data, "methods", str, where), where)


def _options(data, where, got) -> dict:
    return variants.check_options(data.get("options", {}), got["methods"],
                                  got["solver"] == DEFAULT_SOLVER, where)


def _rcom(data, where, got) -> tuple[float, ...]:
    """Communication radii: required exactly when a decentralized method is listed."""
    dec = any(is_decentralized(m) for m in got["methods"])
    if "rcom" not in data:
        if dec:
            raise ConfigError(f"{where}: decentralized methods need 'rcom' (communication radii)")
        return ()
    rcom = _list(data, "rcom", int | float, where)
    if not dec:
        raise ConfigError(f"{where}: 'rcom' is given but no decentralized (dec-) method is listed")
    if not all(math.isfinite(r) and r > 0 for r in rcom):
        raise ConfigError(f"{where}: 'rcom' must be positive finite numbers, got {rcom}")
    if len(set(rcom)) != len(rcom):
        raise ConfigError(f"{where}: 'rcom' lists a radius twice: {rcom}")
    return tuple(float(r) for r in rcom)


def _disjoint(data, where, got) -> bool:
    disjoint = data.get("disjoint", True)
    if not isinstance(disjoint, bool):
        raise ConfigError(f"{where}: 'disjoint' must be true or false")
    return disjoint


def _solver(data, where, got) -> str:
    solver = data.get("solver", DEFAULT_SOLVER)
    if not isinstance(solver, str) or ":" not in solver:
        raise ConfigError(f"{where}: 'solver' must be 'module:attribute', got {solver!r}")
    try:
        check_solver(solver)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None
    return solver


def _figures(data, where, got) -> tuple[str, ...]:
    figures = _list(data, "figures", str, where) if "figures" in data else []
    for f in figures:
        if f not in FIGURES:
            raise ConfigError(f"{where}: unknown figure {f!r} (known: {', '.join(FIGURES)})")
    return tuple(figures)


#: The validator of each :class:`StudyConfig` field, in the order the keys are checked (a
#: validator reads the fields validated before it in ``got``).
_VALIDATORS = (
    ("name", _name), ("semantics", _semantics), ("roadmaps", _roadmaps),
    ("scenarios", _scenarios), ("trials", _trials),
    ("seed", _integer("seed", 0)), ("chunk", _integer("chunk", None, 1, MAX_TRIALS)),
    ("robots", _robots), ("methods", _methods), ("rcom", _rcom),
    ("time_limit", _positive("time_limit", "number of seconds")), ("disjoint", _disjoint),
    ("solver", _solver), ("options", _options),
    ("connect_rcom", _positive("connect_rcom", "number")), ("figures", _figures),
    ("description", lambda data, where, got: str(data.get("description", ""))),
    ("keep_plans", _keep_plans),
)


def config_from_dict(data: dict, where: str = "study config", base_dir: str | None = None
                     ) -> StudyConfig:
    """Validate a parsed TOML table into a :class:`StudyConfig`, key by key
    (:data:`_VALIDATORS`), then load every roadmap once.

    ``base_dir``: relative ``movingai:`` and ``json:`` roadmap paths are taken from there
    (the config file's folder), and so are ``scenarios`` patterns.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a table")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(_KEYS))})")
    for key in ("name", "roadmaps", "robots", "methods"):
        if key not in data:
            raise ConfigError(f"{where}: missing key {key!r}")
    got: dict = {"base_dir": base_dir}
    for key, check in _VALIDATORS:
        got[key] = check(data, where, got)
    del got["base_dir"]
    cfg = StudyConfig(**got)
    try:
        for spec in cfg.roadmaps:
            cfg.roadmap(spec)
    except JaxmrtaError as err:
        raise ConfigError(f"{where}: {err}") from None
    if cfg.scenarios:
        cfg = dataclasses.replace(cfg, scenarios={
            spec: scenarios.load(spec, files, cfg.robots, cfg.roadmap(spec), where)
            for spec, files in cfg.scenarios.items()})
    return cfg


def load_config(path: str | os.PathLike) -> StudyConfig:
    """Read and validate a study TOML file; errors are one-line :class:`ConfigError`."""
    where = os.fspath(path)
    from ..inputs.io import read_bytes
    from ..limits import MAX_CONFIG_BYTES

    raw = read_bytes(path, "study config", ConfigError, MAX_CONFIG_BYTES)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{where}: malformed TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{where}: not UTF-8 text (byte {err.start}): a TOML file is "
                          "UTF-8") from None
    except RecursionError:
        raise ConfigError(f"{where}: malformed TOML: nested too deeply") from None
    except ValueError as err:  # an integer past the interpreter's digit limit
        raise ConfigError(f"{where}: malformed TOML: {' '.join(str(err).split()[:8])}") from None
    return config_from_dict(data, where, base_dir=os.path.dirname(os.path.abspath(where)))
