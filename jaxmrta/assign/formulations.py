"""The MCTA formulations as data (:mod:`jaxmrta.assign.mcta` documents each program).

A *lazy* formulation generates its conflict rows from the pairs ``(i, phi_i)`` that its
solutions use, so it reads only ``conflicts(phi)`` (``A[i, phi_i, k, phi_k]``, from the
chosen trajectories by the occupancy check when no conflict graph is held); the others build
their program on the whole conflict graph ``A`` (eq. 4.19).  This table is the one place that
says which is which.
"""

from __future__ import annotations

import dataclasses

from ..errors import SolverError


@dataclasses.dataclass(frozen=True)
class Formulation:
    """An MCTA formulation: its ``name`` (``formulation=``) and whether it is ``lazy``."""

    name: str
    lazy: bool


#: Every formulation, in the order the error messages list them.
TABLE: tuple[Formulation, ...] = (
    Formulation("lazy", True),
    Formulation("adjacency", False),
    Formulation("incidence", False),
    Formulation("product", False),
    Formulation("conflict-free", False),
    Formulation("lazy-cliques", True),
)

#: Formulation names; ``None`` selects :data:`DEFAULT_FORMULATION`.
FORMULATIONS: tuple[str, ...] = tuple(f.name for f in TABLE)
DEFAULT_FORMULATION = "lazy-cliques"


def check_formulation(name: str | None) -> str | None:
    """``name`` when it is one of :data:`FORMULATIONS` (or ``None``, the default); else
    :class:`~jaxmrta.errors.SolverError` (one line, listing them)."""
    if name is not None and name not in FORMULATIONS:
        raise SolverError(f"unknown MCTA formulation {name!r:.60}: use one of "
                          f"{', '.join(FORMULATIONS)}")
    return name


def is_lazy(name: str | None) -> bool:
    """Whether formulation ``name`` (``None``: :data:`DEFAULT_FORMULATION`) is lazy; an unknown
    name is not (the program that refuses it needs ``A``)."""
    name = DEFAULT_FORMULATION if name is None else name
    return any(f.name == name and f.lazy for f in TABLE)
