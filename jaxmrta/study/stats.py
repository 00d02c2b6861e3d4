"""Statistics over stored rows: medians and quartiles per group and method, MDTA collision
histograms, and the numbers behind the Chapter 6 claims (experiments/REPRODUCTION.md).

Rows are the store's dicts.  ``time`` is the derived measure the figures and the report use for
"execution time": the thesis's execution time (``execution_time``, the sum over steps and
robots of processing time) for the decentralized methods, the wall time of the solve for the
centralized ones (their whole run is one process's processing time).  It leaves out the
kernels' evaluation (D, trajectories, conflict graph: the problem the solver is handed);
``time_with_evaluation`` adds the row's ``evaluation_time`` (computing the distances,
trajectories or conflict graph its method read), as the thesis times MCTA including setting up
the problem (Section 4.2).  Rows stored
without ``evaluation_time`` have no ``time_with_evaluation``.  ``soc_ratio`` is the sum of
costs over the MDTA bound (``lower_bound``) and ``makespan_ratio`` the makespan over
``makespan_lower_bound``; rows stored without those figures have neither.
"""

from __future__ import annotations

import collections

import numpy as np

from ..status import Status
from .variants import entry as _registered_entry
from .variants import method_label

#: (measure, label) in report order.
REPORT_MEASURES: tuple[tuple[str, str], ...] = (
    ("time", "time [s]"),
    ("time_with_evaluation", "time + evaluation [s]"),
    ("total_distance", "total distance"),
    ("loss", "loss"),
    ("soc_ratio", "SoC/LB"),
    ("makespan_ratio", "makespan/b"),
    ("initial_total_distance", "initial total distance"),
    ("initial_collisions", "initial collisions"),
    ("edge_removals", "edge removals"),
    ("goal_exchanges", "goal exchanges"),
    ("messages", "messages"),
)

GROUP_KEY = ("roadmap", "n_robots", "rcom", "method")


#: Derived ratios: the sum of costs over the MDTA bound (eq. B.1), the makespan over ``b``
#: (the least longest distance of any assignment); ``None`` for rows stored without them.
_RATIOS = {"soc_ratio": ("sum_of_costs", "lower_bound"),
           "makespan_ratio": ("makespan", "makespan_lower_bound")}


def value(row: dict, measure: str):
    """A row's measure, with ``time`` derived (see the module docstring); ``None`` if absent."""
    if measure == "time":
        v = row.get("execution_time")
        return row.get("wall_time") if v is None else v
    if measure == "time_with_evaluation":
        t, e = value(row, "time"), row.get("evaluation_time")
        return None if t is None or e is None else t + e
    if measure in _RATIOS:
        top, bottom = (row.get(k) for k in _RATIOS[measure])
        return None if top is None or not bottom else top / bottom
    if measure == "initial_collisions" and row.get("initial_collisions") is None \
            and _assignment_only(row.get("method")) and row.get("status") != Status.ERROR:
        return row.get("collisions")  # an assignment alone: its plan is its initial assignment
    return row.get(measure)


def _assignment_only(method) -> bool:
    """Whether ``method`` is a registered assignment with nothing after it (MDTA, MCTA)."""
    entry = _registered_entry(method) if isinstance(method, str) else None
    return entry is not None and entry.planning == "none"


def values(rows, measure: str) -> np.ndarray:
    """``float64[n]``: ``measure`` (:func:`value`) of the rows without error that hold it."""
    out = [value(r, measure) for r in rows if r.get("status") != Status.ERROR]
    return np.asarray([v for v in out if v is not None], dtype=np.float64)


def quartiles(x) -> tuple[float, float, float] | None:
    """``(Q1, median, Q3)`` (linear interpolation), or ``None`` for no values."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return None
    q1, q2, q3 = np.percentile(x, [25, 50, 75])
    return float(q1), float(q2), float(q3)


def group_rows(rows, key=GROUP_KEY) -> dict[tuple, list[dict]]:
    """Rows grouped by ``key`` (roadmap, N, R_com, method), in sorted key order."""
    out: dict[tuple, list[dict]] = collections.defaultdict(list)
    for r in rows:
        out[tuple(r.get(k) for k in key)].append(r)
    return dict(sorted(out.items(), key=lambda kv: tuple(_sortable(v) for v in kv[0])))


def _sortable(v):
    from .config import CENTRALIZED, DECENTRALIZED
    from .variants import split

    order = DECENTRALIZED + CENTRALIZED  # decentralized first, the centralized reference after
    if isinstance(v, str) and split(v)[0] in order:
        method, tag = split(v)
        return (True, order.index(method), tag)  # a variant after its method
    return (v is not None, v if v is not None else 0)


def summary(rows, measures=REPORT_MEASURES) -> list[dict]:
    """One entry per (roadmap, N, R_com, method): trial and error counts, the share of
    collision-free plans, and ``(Q1, median, Q3)`` of each measure that has values."""
    out = []
    for (roadmap, N, rcom, method), rs in group_rows(rows).items():
        ok = [r for r in rs if r.get("status") != Status.ERROR]
        entry = {"roadmap": roadmap, "n_robots": N, "rcom": rcom, "method": method,
                 "trials": len(rs), "errors": len(rs) - len(ok),
                 "collision_free": (sum(bool(r.get("collision_free")) for r in ok) / len(ok)
                                    if ok else None),
                 "statuses": dict(collections.Counter(r.get("status") for r in rs))}
        for m, _ in measures:
            entry[m] = quartiles(values(ok, m))
        out.append(entry)
    return out


#: The scaling table's and figure's measures (:func:`scaling_summary`): ``(measure, label)``.
SCALING_MEASURES: tuple[tuple[str, str], ...] = (
    ("soc_ratio", "SoC/LB"),
    ("makespan_ratio", "makespan/b"),
    ("solve_time", "solve time [s]"),
)

#: The percentiles the scaling table and figure show: the 10th, the median, the 90th.
SCALING_PERCENTILES = (10, 50, 90)


def percentiles(x, q=SCALING_PERCENTILES) -> tuple[float, ...] | None:
    """The percentiles ``q`` of ``x`` (linear interpolation), or ``None`` for no values."""
    x = np.asarray(x, dtype=np.float64)
    return None if x.size == 0 else tuple(float(v) for v in np.percentile(x, q))


def solved(row: dict) -> bool:
    """Whether a run succeeded: its plan's status is ``"ok"`` (collision-free, every robot at
    its goal, within the time limit)."""
    return row.get("status") == Status.OK


def scaling_summary(rows) -> list[dict]:
    """One entry per (roadmap, N, R_com, method), as the multi-agent path-finding papers
    measure a method: ``runs`` (every stored run, errors included), ``success`` (the share of
    runs that :func:`solved`), and the 10th, 50th and 90th percentiles of
    :data:`SCALING_MEASURES`: the two ratios over the solved runs (a failed plan's costs are
    not a solution's), the solve time over every run that ended without an error."""
    out = []
    for (roadmap, N, rcom, method), rs in group_rows(rows).items():
        ok = [r for r in rs if solved(r)]
        entry = {"roadmap": roadmap, "n_robots": N, "rcom": rcom, "method": method,
                 "runs": len(rs), "success": len(ok) / len(rs) if rs else None}
        for m, _ in SCALING_MEASURES:
            entry[m] = percentiles(values(rs if m == "solve_time" else ok, m))
        out.append(entry)
    return out


def trial_level(rows) -> dict[tuple, dict[int, dict]]:
    """``{(roadmap, N): {trial: row}}`` with one row per trial (for trial-level columns)."""
    out: dict[tuple, dict[int, dict]] = collections.defaultdict(dict)
    for r in rows:
        out[(r["roadmap"], r["n_robots"])].setdefault(r["trial"], r)
    return dict(out)


def mdta_collision_histogram(rows) -> dict[tuple, dict]:
    """Per (roadmap, N): MDTA colliding-pair counts over trials (Figures 6.2(a), 6.3(a)).

    Returns ``{(roadmap, N): {"trials", "counts": {c: trials}, "share_colliding", "max"}}``.
    """
    out = {}
    for key, by_trial in trial_level(rows).items():
        c = [r["mdta_collisions"] for r in by_trial.values() if r.get("mdta_collisions") is not None]
        if not c:
            continue
        counts = collections.Counter(c)
        out[key] = {"trials": len(c), "counts": dict(sorted(counts.items())),
                    "share_colliding": sum(v for k, v in counts.items() if k > 0) / len(c),
                    "max": max(c), "mean": float(np.mean(c))}
    return out


#: The method whose graph modification Figure 6.3(d) counts.
FIG6_3_GM = "mdta+gm"

#: The two methods whose median times Section 6.1 compares (MDTA+GM is the faster).
TIME_CLAIM = ("mdta+gm", "mcta+gm")


def claims(rows) -> list[tuple[str, str]]:
    """Chapter 6 claims that the rows can speak to: ``[(claim, our number)]``."""
    out = []
    hist = mdta_collision_histogram(rows)
    for (roadmap, N), h in hist.items():
        out.append((f"MDTA assignments with collisions ({roadmap}, N = {N})",
                    f"{100 * h['share_colliding']:.1f}% of {h['trials']} trials, at most "
                    f"{h['max']} colliding pairs (mean {h['mean']:.2f})"))
    groups = group_rows(rows)
    for (roadmap, N, _rcom, method), rs in groups.items():
        ok = [r for r in rs if r.get("status") != Status.ERROR]
        if not ok:
            continue
        entry = _registered_entry(method)
        if entry is None or entry.decentralized:
            continue
        if entry.assignment.minimizes_collisions and entry.planning in ("none", "gm"):
            init = [value(r, "initial_collisions") if entry.planning == "gm" else r.get("collisions")
                    for r in ok]
            init = [v for v in init if v is not None]
            if init:
                free = sum(v == 0 for v in init)
                out.append((f"MCTA collision-free ({roadmap}, N = {N})",
                            f"{free} of {len(init)} trials ({100 * free / len(init):.1f}%); "
                            f"max {max(init)} colliding pairs"))
        if entry.planning == "gm":
            loss = collections.Counter(int(r["loss"]) for r in ok if r.get("loss") is not None)
            cf = sum(bool(r.get("collision_free")) for r in ok)
            out.append((f"{method} loss ({roadmap}, N = {N})",
                        f"collision-free in {cf} of {len(ok)}; loss counts "
                        + ", ".join(f"{k}: {v}" for k, v in sorted(loss.items()))))
    for measure, what in (("time", "time"), ("time_with_evaluation", "time + evaluation")):
        by_group = collections.defaultdict(dict)
        for (roadmap, N, rcom, method), rs in groups.items():
            q = quartiles(values(rs, measure))
            if q:
                by_group[(roadmap, N, rcom)][method] = q[1]
        fast, slow = TIME_CLAIM
        for (roadmap, N, _rcom), med in by_group.items():
            if fast in med and slow in med:
                out.append((f"median {what} {method_label(fast)} vs {method_label(slow)} "
                            f"({roadmap}, N = {N})",
                            f"{med[fast] * 1e3:.1f} ms vs {med[slow] * 1e3:.1f} ms "
                            f"({med[slow] / max(med[fast], 1e-12):.1f}x)"))
    return out


def format_q(q, scale: float = 1.0, digits: int = 3) -> str:
    """``median [Q1, Q3]`` with ``digits`` significant digits; ``-`` for none."""
    if q is None:
        return "-"
    q1, m, q3 = (v * scale for v in q)
    return f"{_g(m, digits)} [{_g(q1, digits)}, {_g(q3, digits)}]"


def _g(v: float, digits: int) -> str:
    if float(v).is_integer() and abs(v) < 10**digits:
        return str(int(v))
    return f"{v:.{digits}g}"
