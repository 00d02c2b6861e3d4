"""Size limits, checked before anything is allocated, and the integer checks that every
reader of numbers (instance JSON, study TOML, the command line, solution text) shares.

Imports nothing heavier than :mod:`jaxmrta.errors`, so that the command line refuses an
oversized request without loading NumPy's or JAX's allocators.

==========================  ===================================================================
:data:`MAX_CELLS`           vertices of a ``grid:``/``hex:`` roadmap or cells of a MovingAI map
:data:`MAX_TRIALS`          trials of one study
:data:`MAX_PLACEMENTS`      trials x robots of one study group (its deployments table)
:data:`SEED_RANGE`          seeds: 64-bit signed integers
:data:`MAX_DIGITS`          digits of one integer in a text file
:data:`CONFLICT_GRAPH_BUDGET`  bytes of the conflict graph and the kernels' tables behind it
:data:`MAX_INPUT_BYTES`     bytes of one input file: instance, roadmap or plan JSON, solution
                            text, MovingAI map or scenario
:data:`MAX_CONFIG_BYTES`    bytes of one study TOML file
:data:`MAX_WORKERS_PER_CPU` ``--workers`` per CPU of the machine
:data:`MAX_ANIMATED_POSITIONS`  robots x time steps of one ``plot --animate``
==========================  ===================================================================
"""

from __future__ import annotations

from .errors import JaxmrtaError, SolverError
from .semantics import Semantics

#: Vertices of a generated roadmap (``grid:``, ``hex:``) or cells of a MovingAI map: 2^22
#: (a 2048 x 2048 grid), above every MovingAI benchmark map; a grid this size takes about
#: 0.3 GB on the host.
MAX_CELLS: int = 1 << 22

#: Trials of one study (its TOML ``trials`` or ``--trials``).
MAX_TRIALS: int = 10**7

#: Robot placements (trials x N) of one study group: the deployments are drawn for every
#: trial at once, two ``int32`` per placement (800 MB at the limit).
MAX_PLACEMENTS: int = 10**8

#: Seeds: 64-bit signed integers.
SEED_RANGE: tuple[int, int] = (-(1 << 63), (1 << 63) - 1)

#: Digits of one integer read from a text file (solution text); Python's own limit for
#: ``int(str)`` is 4300.
MAX_DIGITS: int = 18

#: Bytes of the dense conflict graph ``A`` (``N^4`` booleans), and of the kernels' tables
#: that build it, above which it is refused instead of computed: 2 GB, reached at
#: ``N = 212`` robots.
CONFLICT_GRAPH_BUDGET: int = 2 * 10**9

#: Bytes of one input file (instance, roadmap or plan JSON, solution text, MovingAI map or
#: scenario), read by :func:`jaxmrta.inputs.io.read_bytes`: 256 MiB, above the instance JSON of a
#: roadmap at :data:`MAX_CELLS` (about 210 MB for a 2048 x 2048 grid).
MAX_INPUT_BYTES: int = 1 << 28

#: Bytes of one study TOML file: 1 MiB (the thesis's configs take under 2 kB).
MAX_CONFIG_BYTES: int = 1 << 20

#: ``--workers`` of a study, per CPU of the machine (``os.cpu_count()``): more processes than
#: this only queue for the CPUs, each with its own copy of JAX.
MAX_WORKERS_PER_CPU: int = 4

#: Robot positions drawn by ``plot --animate`` (robots x frames), above which the animation
#: is refused with this limit (a still figure has none); below it ``plot --animate`` shows
#: its progress on a terminal.  A frame costs about 36 us per robot (2,000 robots on
#: den520d: 268 frames in 19.5 s of CPU), so the limit is about 40 s of drawing.
MAX_ANIMATED_POSITIONS: int = 1_000_000

#: Elements of one kernel table: indices are ``int32``.
_INT32_ELEMENTS: int = (1 << 31) - 1


def format_bytes(n: int) -> str:
    """``n`` bytes in KiB, MiB or GiB (``"256 MiB"``)."""
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:g} {unit}"
    return f"{n} bytes"


def _shown(value) -> str:
    """``repr(value)``, or its number of digits for a long integer."""
    if isinstance(value, int) and len(str(abs(value))) > 30:
        return f"an integer of {len(str(abs(value)))} digits"
    return repr(value)


def check_int(value, what: str, low: int | None = None, high: int | None = None,
              error: type[JaxmrtaError] = JaxmrtaError) -> int:
    """``value`` when it is an integer (a ``bool`` is not) within ``[low, high]``; ``error``
    naming ``what`` otherwise."""
    if (isinstance(value, bool) or not isinstance(value, int)
            or (low is not None and value < low) or (high is not None and value > high)):
        span = " ".join(p for p in ("" if low is None else f"from {low:,}",
                                    "" if high is None else f"to {high:,}") if p)
        raise error(f"{what} must be an integer{' ' + span if span else ''}, got {_shown(value)}")
    return value


def check_seed(value, what: str = "seed", error: type[JaxmrtaError] = JaxmrtaError) -> int:
    """``value`` when it is an integer in :data:`SEED_RANGE`; ``error`` naming ``what``
    otherwise."""
    lo, hi = SEED_RANGE
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise error(f"{what} must be an integer from -2**63 to 2**63-1, got {_shown(value)}")
    return value


def parse_int(text: str, what: str, error: type[JaxmrtaError] = JaxmrtaError) -> int:
    """The integer written as ``text`` (an optional sign and at most :data:`MAX_DIGITS`
    digits); ``error`` naming ``what`` otherwise."""
    digits = text.strip().lstrip("+-")
    if not digits.isdigit() or not digits.isascii():
        raise error(f"{what}: expected an integer, got {text.strip()[:40]!r}")
    if len(digits) > MAX_DIGITS:
        raise error(f"{what}: an integer of {len(digits)} digits (at most {MAX_DIGITS})")
    return int(text)


def check_workers(n, error: type[JaxmrtaError] = JaxmrtaError) -> int:
    """``n`` when it is a number of worker processes from 1 to :data:`MAX_WORKERS_PER_CPU`
    times the machine's CPU count; ``error`` with one line otherwise."""
    import os

    cpus = os.cpu_count() or 1
    return check_int(n, f"workers (at most {MAX_WORKERS_PER_CPU} per CPU, {cpus} CPUs here)",
                     1, MAX_WORKERS_PER_CPU * cpus, error)


def check_cells(n: int, what: str, error: type[JaxmrtaError] = JaxmrtaError) -> None:
    """Refuse a roadmap of more than :data:`MAX_CELLS` vertices or cells, before building it."""
    if n > MAX_CELLS:
        raise error(f"{what} has {n:,} cells, above the limit of {MAX_CELLS:,} (a 2048 x 2048 "
                    "grid)")


def conflict_graph_bytes(n_robots: int, n_vertices: int = 0, steps: int = 0,
                         semantics: Semantics | str = "vanish", *, dense: bool = True) -> int:
    """Bytes the conflict graph of one deployment takes: the dense ``A`` (``N^4``) when
    ``dense``, else the packed rows (``N^4 / 8``), plus the kernels' occupancy tables
    (``uint32[T+2, V+1, W]``, three of them under ``"stay"``) when ``n_vertices`` and
    ``steps`` (``T + 1``) are given."""
    N = n_robots
    words = -(-N * N // 32)
    graph = N ** 4 if dense else N * N * words * 4
    tables = (steps + 1) * (n_vertices + 1) * words * 4 * (3 if Semantics.parse(semantics).parks else 1)
    return graph + (tables if n_vertices and steps else 0)


def check_conflict_graph(n_robots: int, n_vertices: int = 0, steps: int = 0,
                         semantics: Semantics | str = "vanish", *, dense: bool = True,
                         needed_by: str = "this computation") -> None:
    """Refuse, before allocating, a conflict graph above :data:`CONFLICT_GRAPH_BUDGET`
    (:func:`conflict_graph_bytes`: the dense ``A`` when ``dense``, plus the kernels' tables
    when ``n_vertices`` and ``steps`` are given) or whose kernel tables would overflow
    ``int32`` indices.  Every path that builds ``A`` checks here: :func:`jaxmrta.solve`, the
    pipeline's ``evaluate`` and ``iter_evaluate`` (:mod:`jaxmrta.evaluation`), ``jaxmrta conflicts``.

    Raises:
      SolverError: one line naming ``needed_by``, N and the memory it would need.
    """
    N = n_robots
    need = conflict_graph_bytes(N, n_vertices, steps, semantics, dense=dense)
    elements = (steps + 1) * (n_vertices + 1) * -(-N * N // 32)
    if need <= CONFLICT_GRAPH_BUDGET and elements <= _INT32_ELEMENTS:
        return
    what = (f"N^4 = {need:,} bytes" if dense and not (n_vertices and steps)
            else f"{need:,} bytes with the kernels' tables ({n_vertices} vertices, {steps} steps)")
    raise SolverError(
        f"{needed_by} needs the conflict graph A: {what} ({need / 1e9:.1f} GB) for N = {N}, "
        f"above the budget of {CONFLICT_GRAPH_BUDGET / 1e9:g} GB "
        "(jaxmrta.limits.CONFLICT_GRAPH_BUDGET); use mdta+gm, mdta+st or mdta")
