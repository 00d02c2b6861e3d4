"""The catalog of methods: :class:`Method`, a pair of stages with its label and colour, and
:data:`METHODS`, the registered names (aliases) of the methods, filled by :func:`register`
(the built-in ones in :mod:`jaxmrta.methods.builtin`).  :mod:`jaxmrta.methods.registry`
re-exports every name here and solves with them."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

from ..errors import SolverError
from ..inputs.instance import Instance
from ..plan import Plan
from ..source import TrajectorySource
from .assignment import Assignment

#: A method as one callable: ``(instance, evaluation, options) -> Plan``.
MethodFn = Callable[[Instance, TrajectorySource | None, dict], Plan]


@dataclasses.dataclass(frozen=True)
class Method:
    """A method: an ``assignment`` stage (:class:`~jaxmrta.methods.assignment.Assignment`)
    and a ``planner`` (a :class:`~jaxmrta.methods.planning.Planning`), registered as
    ``name``, with its ``label`` in figures and tables (default: the name) and its matplotlib
    ``colour`` (``None``: the figure's colour cycle).  Everything else follows from the
    stages (the attributes below), so that no caller parses the name."""

    name: str
    assignment: Assignment
    planner: object  # a Planning: the catalog imports no planning stage (they import it)
    label: str | None = None
    colour: str | None = None

    @property
    def fn(self) -> MethodFn:
        """The callable ``(instance, evaluation, options) -> Plan``."""
        return functools.partial(self.planner.run, self.name, self.assignment)

    @property
    def options(self) -> frozenset:
        """The keyword options it accepts beyond ``semantics`` and ``time_limit``
        (``allow_wait`` among them when it takes waits)."""
        return (frozenset(self.assignment.options) | frozenset(self.planner.options)
                | ({"allow_wait"} if self.waits else set()))

    @property
    def formulation(self) -> bool:
        """Whether it takes ``formulation=`` (the MCTA methods)."""
        return self.assignment.takes_formulation

    def needs_for(self, options: dict) -> str:
        """What the method needs with these options, one of
        :data:`jaxmrta.methods.assignment.NEEDS`."""
        return self.planner.needs(self.assignment, options)

    @property
    def kind(self) -> str:
        """One of :data:`jaxmrta.methods.planning.KINDS`; a decentralized method takes
        ``rcom=`` and is drawn per communication radius in studies."""
        return self.planner.kind

    @property
    def decentralized(self) -> bool:
        """Whether :attr:`kind` is ``"decentralized"`` (the method takes ``rcom=``)."""
        return self.kind == "decentralized"

    @property
    def waits(self) -> bool:
        """Whether it can plan with waits (``allow_wait=True``)."""
        return self.planner.waits

    @property
    def initial(self) -> str:
        """The initial assignment's name (``"mdta"``, ``"mcta"``, ``"rmcta"``,
        ``"brute-force"``, ``"random"``)."""
        return self.assignment.name

    @property
    def planning(self) -> str:
        """What follows the assignment, one of :data:`jaxmrta.methods.planning.PLANNING`."""
        return self.planner.name

    def check(self, instance) -> None:
        """Refuse an instance the method cannot take, before any work (MCTA above its size)."""
        self.assignment.check(instance)

    def modules(self, options: dict | None = None) -> tuple[str, ...]:
        """The modules the method imports on first use with these options (a study's workers
        import them before their first trial)."""
        options = dict(options or {})
        return tuple(dict.fromkeys((*self.assignment.modules, *self.planner.modules(options))))


METHODS: dict[str, Method] = {}


def _check_name(name, replace: bool) -> None:
    if not isinstance(name, str) or not name.strip() or name != name.strip():
        raise SolverError(f"a method name must be a non-empty string without surrounding "
                          f"spaces, got {name!r:.40}")
    if name in METHODS and not replace:
        raise SolverError(f"method {name!r} is already registered: pass replace=True to "
                          "replace it")


def register(name: str, assignment: Assignment, planner, *, label: str | None = None,
             colour: str | None = None, replace: bool = False) -> Method:
    """Register ``name`` as the method of an assignment stage and a planning stage (or, with
    ``replace=True``, replace the method of that name) and return its :class:`Method`.

    Raises:
      SolverError: one line: an empty or non-string name, a name already registered without
        ``replace=True``, stages that are not an
        :class:`~jaxmrta.methods.assignment.Assignment` and a
        :class:`~jaxmrta.methods.planning.Planning`.
    """
    _check_name(name, replace)
    if not isinstance(assignment, Assignment) or not callable(getattr(planner, "run", None)):
        raise SolverError(f"method {name!r}: pass an assignment stage and a planning stage "
                          f"(jaxmrta.methods.assignment, jaxmrta.methods.planning), got "
                          f"{type(assignment).__name__} and {type(planner).__name__}")
    METHODS[name] = method = Method(name, assignment, planner, label, colour)
    return method


def method_label(name: str) -> str:
    """The figure label of a method (its name when it is not registered or has none)."""
    entry = METHODS.get(name)
    return entry.label if entry is not None and entry.label else name


def is_decentralized(name: str) -> bool:
    """Whether ``name`` is a registered decentralized method."""
    entry = METHODS.get(name)
    return entry is not None and entry.decentralized


def first_alias(assignment: Assignment, kind: str) -> str | None:
    """The first registered name of a method of ``kind`` with this assignment stage
    (``None`` when there is none)."""
    return next((name for name, m in METHODS.items()
                 if m.assignment == assignment and m.kind == kind), None)
