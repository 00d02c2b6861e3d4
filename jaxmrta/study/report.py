"""The markdown report of a study database: medians and quartiles per method and size."""

from __future__ import annotations

import os

import numpy as np

from ..errors import JaxmrtaError
from ..status import Status
from . import stats
from .stats import FIG6_3_GM
from .store import Store
from .variants import entry


def _rcom(v) -> str:
    return "-" if v is None else f"{v:g}"


def summary_table(rows, measures=stats.REPORT_MEASURES) -> str:
    """A markdown table, one line per (roadmap, N, R_com, method): ``median [Q1, Q3]``."""
    entries = stats.summary(rows, measures)
    shown = [(m, label) for m, label in measures if any(e[m] is not None for e in entries)]
    head = ["roadmap", "N", "R_com", "method", "trials", "errors", "collision-free"]
    head += [label for _, label in shown]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in entries:
        cf = "-" if e["collision_free"] is None else f"{100 * e['collision_free']:.0f}%"
        cells = [e["roadmap"], str(e["n_robots"]), _rcom(e["rcom"]), e["method"],
                 str(e["trials"]), str(e["errors"]), cf]
        cells += [stats.format_q(e[m]) for m, _ in shown]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def scaling_table(rows) -> str:
    """A markdown table, one line per (roadmap, N, R_com, method): runs, success rate, and
    ``median [P10, P90]`` of SoC/LB, makespan/b and the solve time
    (:func:`jaxmrta.study.stats.scaling_summary`)."""
    head = ["roadmap", "N", "R_com", "method", "runs", "success"]
    head += [label for _, label in stats.SCALING_MEASURES]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in stats.scaling_summary(rows):
        cells = [e["roadmap"], str(e["n_robots"]), _rcom(e["rcom"]), e["method"], str(e["runs"]),
                 "-" if e["success"] is None else f"{100 * e['success']:.0f}%"]
        cells += [stats.format_q(e[m], digits=4) for m, _ in stats.SCALING_MEASURES]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: The most MDTA collision counts :func:`histogram_table` gives a column each.
HISTOGRAM_COLUMNS = 20


def histogram_table(rows) -> str:
    """Figures 6.2(a) and 6.3(a) as a markdown table: per (roadmap, N) the trials, the share with
    an MDTA collision, the largest count, and the trials per MDTA collision count
    (:func:`jaxmrta.study.stats.mdta_collision_histogram`); ``""`` when no row holds one.
    Where some count passes :data:`HISTOGRAM_COLUMNS` (field-size deployments: thousands of
    colliding pairs) one column gives the counts' ``median [P10, P90]`` instead."""
    hist = stats.mdta_collision_histogram(rows)
    if not hist:
        return ""
    top = max(max(h["counts"]) for h in hist.values())
    wide = top > HISTOGRAM_COLUMNS
    head = ["roadmap", "N", "trials", "with collisions", "max"]
    head += ["MDTA colliding pairs median [P10, P90]"] if wide else [str(c) for c in range(top + 1)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (roadmap, N), h in hist.items():
        cells = [roadmap, str(N), str(h["trials"]), f"{100 * h['share_colliding']:.1f}%",
                 str(h["max"])]
        if wide:
            counts = np.repeat(list(h["counts"]), list(h["counts"].values()))
            cells.append(stats.format_q(stats.percentiles(counts)))
        else:
            cells += [str(h["counts"].get(c, 0)) for c in range(top + 1)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def collisions_table(rows) -> str:
    """Figure 6.3(b-d) as numbers: per MDTA collision count, each method's median time, its
    trials with a loss, and MDTA+GM's median edge removals and goal exchanges."""
    if len({(r["roadmap"], r["n_robots"]) for r in rows}) != 1:
        return ""
    methods = [m for m in dict.fromkeys(r["method"] for r in sorted(
        rows, key=lambda r: stats._sortable(r["method"])))]
    counts = sorted({r["mdta_collisions"] for r in rows if r.get("mdta_collisions") is not None})
    if not counts:
        return ""
    head = ["MDTA collisions", "trials"] + [f"{m} time [ms]" for m in methods]
    gm_methods = [m for m in methods if entry(m) is not None and entry(m).planning == "gm"]
    head += [f"{m} trials with loss" for m in gm_methods]
    head += [f"{FIG6_3_GM} edge removals", f"{FIG6_3_GM} goal exchanges"] if FIG6_3_GM in methods else []
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in counts:
        rs = [r for r in rows if r.get("mdta_collisions") == c and r.get("status") != Status.ERROR]
        cells = [str(c), str(len({r["trial"] for r in rs}))]
        for m in methods:
            q = stats.quartiles(stats.values([r for r in rs if r["method"] == m], "time"))
            cells.append("-" if q is None else f"{q[1] * 1e3:.3g}")
        for m in gm_methods:
            loss = [r["loss"] for r in rs if r["method"] == m and r.get("loss") is not None]
            cells.append(f"{sum(v > 0 for v in loss)} (max {max(loss, default=0)})")
        if FIG6_3_GM in methods:
            gm = [r for r in rs if r["method"] == FIG6_3_GM]
            for m in ("edge_removals", "goal_exchanges"):
                q = stats.quartiles(stats.values(gm, m))
                cells.append(stats.format_q(q))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _scenario_note(config: dict) -> str:
    """`` Trials from scenario files: ...`` for a study with ``scenarios``, else ``""``."""
    parts = []
    for spec, files in (config.get("scenarios") or {}).items():
        names = [os.path.basename(f[0]) for f in files[:config["trials"]]]
        shown = ", ".join(names) if len(names) <= 3 else f"{names[0]} ... {names[-1]}"
        parts.append(f"{spec}: {len(names)} files ({shown})")
    return f" Trials from MovingAI scenario files: {'; '.join(parts)}." if parts else ""


def shows_scaling(rows, config: dict | None) -> bool:
    """Whether a study's report shows the scaling table: its figures include the
    ``"scaling"`` layout (named, or the default), or, without a config, its rows hold
    several N."""
    if config:
        from .figures import default_figures

        return "scaling" in (config.get("figures") or default_figures(config))
    return len({r["n_robots"] for r in rows}) > 1


def study_report(name: str, rows, config: dict | None = None) -> str:
    """The markdown section of one study: its config in a sentence (when given), the summary
    table, the scaling table (:func:`shows_scaling`), the MDTA collision histogram, the table
    per MDTA collision count, the numbers behind the Chapter 6 claims, and the first error."""
    parts = [f"## Study `{name}`", ""]
    if config:
        parts.append(
            f"{config.get('description') or ''} Roadmaps {', '.join(config['roadmaps'])}; "
            f"N in {config['robots']}; methods {', '.join(config['methods'])}"
            + (f"; R_com in {config['rcom']}" if config.get("rcom") else "")
            + f"; {config['trials']} trials, seed {config['seed']}, semantics "
            f"{config['semantics']}.".strip() + _scenario_note(config))
        parts.append("")
    parts += [f"{len(rows)} rows. Each cell: median [Q1, Q3] over the trials without error; "
              "time is the solve's wall time (centralized) or the thesis's execution time "
              "(decentralized), in seconds; time + evaluation adds the time of computing what "
              "the method read (D, trajectories, conflict graph).", "", summary_table(rows), ""]
    if shows_scaling(rows, config):
        parts += ["Per roadmap, N and method, as the multi-agent path-finding papers measure a "
                  "method: runs; success rate (the share of runs whose plan is `ok`: "
                  "collision-free, within the time limit); median [10th, 90th percentile] of "
                  "the sum of costs over `lower_bound` and of the makespan over "
                  "`makespan_lower_bound` (over the successful runs) and of the solve time in "
                  "seconds (over the runs without error).", "", scaling_table(rows), ""]
    hist = histogram_table(rows)
    if hist:
        parts += ["MDTA colliding robot pairs per trial (number of trials per count):", "",
                  hist, ""]
    by_c = collisions_table(rows)
    if by_c:
        parts += ["Per number of MDTA collisions (Figure 6.3(b)-(d)):", "", by_c, ""]
    claims = stats.claims(rows)
    if claims:
        parts += ["Numbers behind the Chapter 6 claims:", ""]
        parts += [f"- {c}: {v}" for c, v in claims] + [""]
    errors = [r for r in rows if r.get("status") == Status.ERROR]
    if errors:
        parts += [f"{len(errors)} rows failed; first: trial {errors[0]['trial']} "
                  f"{errors[0]['method']}: {errors[0]['error']}", ""]
    return "\n".join(parts)


def report(db: str, study: str | None = None) -> str:
    """Markdown for every study in ``db`` (or one), as ``jaxmrta report DB`` prints it.

    Each study shows the rows of its latest config; rows of an earlier config stored under
    the same name are counted in a note, not mixed in.  The database is opened read-only
    (:class:`Store` with ``readonly=True``).

    Raises:
      JaxmrtaError: ``db`` is not a study store, or it holds no study ``study`` (the
        message lists those it holds).
    """
    with Store(db, readonly=True) as store:
        configs = store.studies()
        present = store.names()
        if study is not None and study not in present:
            raise JaxmrtaError(f"{db}: no study {study!r} in this store (studies: "
                               f"{', '.join(present) or 'none'})")
        parts = [f"# jaxmrta study report: `{db}`", ""]
        for name in [study] if study else sorted(configs) or present:
            config = configs.get(name)
            hashes = config.get("config_hashes") if config else None
            rows = store.rows(name, config_hashes=hashes or None)
            parts.append(study_report(name, rows, config))
            older = store.count(name) - len(rows)
            if older:
                parts += [f"Note: {older} stored rows of study `{name}` come from another "
                          "config of the same name (it changed since they were run) and are "
                          "not shown.", ""]
    return "\n".join(parts)
