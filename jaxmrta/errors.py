"""Errors raised by jaxmrta.

Every error caused by bad input is a ``ValueError`` subclass whose message is one line,
the same line that the command-line interface prints on stderr before exiting with code 2.
Every exception class of the package is defined here.
"""

from __future__ import annotations


class JaxmrtaError(ValueError):
    """Base class of every bad-input error in jaxmrta (a ``ValueError``)."""


class RoadmapError(JaxmrtaError):
    """A roadmap that is not an undirected, simple, non-empty graph with valid coordinates."""


class InstanceError(JaxmrtaError):
    """An instance (starts, goals, roadmap) that cannot be planned, or malformed instance JSON."""


class PlanError(JaxmrtaError):
    """Malformed plan JSON (a plan that parses but is wrong is reported by ``check``, not raised)."""


class SolverError(JaxmrtaError):
    """A method or option that cannot be applied to this instance (unknown method, too large...)."""


class TimeLimitError(SolverError):
    """The time limit passed before a method had what it plans from (the distance tables):
    there is no plan to return.  The command line answers it with exit code 3."""


class SemanticsError(JaxmrtaError):
    """A collision semantics other than ``"vanish"`` and ``"stay"``
    (:meth:`jaxmrta.semantics.Semantics.parse`)."""


class RcomError(SolverError):
    """A communication radius below the roadmap's safe minimum (Section 5.2)."""


class DisconnectedError(SolverError):
    """The communication network is disconnected, so CBAA cannot reach consensus (Section 5.1)."""


class OutputError(JaxmrtaError):
    """An output file that a command was not asked to write and did not write itself
    (:mod:`jaxmrta.outputs`)."""


class ConfigError(JaxmrtaError):
    """A study configuration that cannot be run."""


class CertificateError(JaxmrtaError):
    """A bound computed by the validator whose certificate fails (a defect of the validator,
    never of the plan checked)."""
