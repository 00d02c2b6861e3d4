"""A study's methods and their options: registered methods and labelled variants of them.

``methods`` lists registered method names (:data:`jaxmrta.methods.registry.METHODS`) and
*variants* ``METHOD@TAG``: the registered ``METHOD`` run under its own label, with the options
of its own table.  One method under several option sets is one study::

    methods = ["mdta+gm@sum", "mdta+gm@makespan", "mdta+st"]

    [options."mdta+gm@sum"]        # MDTA+GM with waits, the default sum-of-costs objective
    allow_wait = true

    [options."mdta+gm@makespan"]   # the same method under the makespan objective
    allow_wait = true
    objective = "makespan"

Each label's options are its table alone: a variant inherits nothing from
``[options."METHOD"]``, and the base method need not be listed.  ``TAG`` is letters, digits,
``.``, ``_`` and ``-`` (it is part of the run's plan file names).  The label is the method
everywhere downstream: the rows' ``method`` column, the report's tables, the figures (the
registry's label followed by ``(TAG)``; the registry's colour goes to the first line of a
method, later ones get colours no other line has) and ``jaxmrta report --plans``'s file
names.  A run's config hash does not name its method (:meth:`StudyConfig.groups
<jaxmrta.study.config.StudyConfig.groups>`): a variant's rows are told apart by their label,
and a config without variants keeps its hashes.

Checked when the config loads, each a one-line :class:`~jaxmrta.errors.ConfigError`: an
unknown method, before or after ``@``; a tag with other characters; a label listed twice;
an option the registered method does not take.
"""

from __future__ import annotations

import json
import math
import re

from ..assign.mcta import DEFAULT_FORMULATION, FORMULATIONS
from ..assign.objectives import check_objective
from ..errors import ConfigError, SolverError
from ..methods import registry
from ..methods.registry import METHODS

#: What separates a registered method's name from a variant's tag.
SEPARATOR = "@"

#: The characters of a tag: those every file system keeps in a file name.
_TAG = re.compile(r"[A-Za-z0-9._-]+")


def split(label: str) -> tuple[str, str]:
    """``(registered method, tag)`` of a label; the tag is ``""`` for a registered name."""
    if label in METHODS or SEPARATOR not in label:
        return label, ""
    method, _, tag = label.partition(SEPARATOR)
    return method, tag


def registered(label: str) -> str:
    """The registered method that the run labelled ``label`` solves with."""
    return split(label)[0]


def entry(label: str):
    """The registry's :class:`~jaxmrta.methods.registry.Method` of a label, or ``None``."""
    return METHODS.get(registered(label))


def is_decentralized(label: str) -> bool:
    """Whether ``label`` names a registered decentralized method or a variant of one."""
    return registry.is_decentralized(registered(label))


def method_label(label: str) -> str:
    """The figure label: the registry's, with ``" (TAG)"`` after it for a variant."""
    method, tag = split(label)
    return registry.method_label(method) + (f" ({tag})" if tag else "")


def order(label: str) -> tuple:
    """A sort key: registered methods in the registry's order, each followed by its
    variants by tag; names of no registered method after them all, by name."""
    method, tag = split(label)
    known = tuple(METHODS)
    return (0, known.index(method), tag) if method in known else (1, 0, label)


def check_methods(methods: list[str], where: str) -> tuple[str, ...]:
    """The labels of ``methods``: registered names (the registry read now, so a method
    registered after import counts) and variants ``METHOD@TAG`` of them."""
    known = tuple(METHODS)
    for m in methods:
        method, tag = split(m)
        if method not in known:
            what = f"method {method!r} in variant {m!r}" if SEPARATOR in m else f"method {m!r}"
            raise ConfigError(f"{where}: unknown {what} (known: {', '.join(known)})")
        if SEPARATOR in m and m not in known and not _TAG.fullmatch(tag):
            raise ConfigError(f"{where}: variant {m!r}: the tag after {SEPARATOR!r} must be "
                              "letters, digits, '.', '_' or '-' (it names the run's plan files)")
    if len(set(methods)) != len(methods):
        raise ConfigError(f"{where}: 'methods' lists a method twice")
    return tuple(methods)


def check_options(options, methods: tuple[str, ...], registered_solver: bool, where: str
                  ) -> dict:
    """Per-label keyword options of the labels ``methods``, checked against the registry when
    ``registered_solver`` (the study runs the default solve function)."""
    if not isinstance(options, dict) or not all(isinstance(v, dict) for v in options.values()):
        raise ConfigError(f"{where}: 'options' must be a table of tables, one per method")
    for m in options:
        if m not in methods:
            raise ConfigError(f"{where}: options given for {m!r}, which 'methods' does not list")
        if registered_solver:
            _check_options(m, options[m], where)
    return {k: dict(v) for k, v in options.items()}


def effective(label: str, opts: dict) -> dict:
    """A run's options with the defaults that may move made explicit, so that the config
    hash names what the trials ran with: the slack of the ``"makespan"`` objective, and an
    MCTA method's formulation (:data:`~jaxmrta.assign.mcta.DEFAULT_FORMULATION`).  The
    formulation ``"lazy"`` is named by its absence: stores written when it was the default
    keep their config hashes under ``formulation = "lazy"`` (:func:`hashed`)."""
    if opts.get("objective") == "makespan" and "slack" not in opts:
        opts = dict(opts, slack=check_objective("makespan")[1])
    if entry(label).formulation:
        opts = dict(opts, formulation=opts.get("formulation", DEFAULT_FORMULATION))
    return opts


def hashed(opts: tuple) -> list:
    """The effective options as the config hash names them: all but ``formulation =
    "lazy"`` (see :func:`effective`)."""
    return [list(o) for o in opts if o != ("formulation", "lazy")]


def _check_options(label: str, opts: dict, where: str) -> None:
    """Each option of ``[options."LABEL"]`` must be one that ``solve(..., method)`` takes for
    the label's registered method."""
    method = registered(label)
    e = METHODS[method]
    accepted = set(e.options) - {"rcom"} | ({"formulation"} if e.formulation else set())
    for key, value in opts.items():
        at = f"{where}: [options.{json.dumps(label)}] {key!r}"
        if key == "rcom":
            raise ConfigError(f"{at}: give radii in the top-level 'rcom' list")
        if key not in accepted:
            raise ConfigError(f"{at}: unknown option of {method!r} (accepted: "
                              f"{', '.join(sorted(accepted)) or 'none'})")
        if key == "formulation" and value not in FORMULATIONS:
            raise ConfigError(f"{at}: must be one of {', '.join(FORMULATIONS)}, got {value!r}")
        if key in ("objective", "slack"):
            try:
                check_objective(opts.get("objective", "sum"), opts.get("slack"))
            except SolverError as err:
                raise ConfigError(f"{at}: {err}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{at}: must be finite, got {value!r}")
