"""Figures as the thesis draws them (Figures 6.2 to 6.7), from stored rows, as PNG and PDF.

matplotlib is imported lazily, with the Agg backend, so the rest of the package never needs it.

Layouts:

``fig6_2``  per roadmap: (a) trials per MDTA collision count for each N, (b) time and (c) total
            distance box plots per N and method.
``fig6_3``  (a) histogram of MDTA collisions, (b) time, (c) loss against MDTA, (d) edge
            removals and goal exchanges of MDTA+GM, per MDTA collision count.
``fig6_4``  (a) time, (b) total distance, (c) messages per N; decentralized methods and the
            centralized reference (``fig6_6``: the same per R_com).
``fig6_5``  the initial assignment: (a) its total distance, (b) goal exchanges, (c) its
            potential collisions, (d) edge removals per N (``fig6_7``: per R_com).
``scaling`` the multi-agent path-finding papers' measures against N, a row of panels per
            roadmap: (a) success rate, (b) sum of costs over ``lower_bound``, (c) makespan
            over ``makespan_lower_bound``, (d) solve time (log scale); one line per method
            (and R_com) with the registry's label and colour, the median with the 10th-90th
            percentile band (:func:`jaxmrta.study.stats.scaling_summary`).  The default for
            a study with several N.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ConfigError, JaxmrtaError
from ..outputs import FIGURE_METADATA
from ..status import Status
from . import stats, variants
from .variants import is_decentralized, method_label

#: The label prefix of a centralized method drawn as the reference in a decentralized figure.
REFERENCE = "centralized "


def _entry(method: str):
    """The registry's :class:`~jaxmrta.methods.registry.Method` of a figure's method name or
    variant label, or ``None``."""
    return variants.entry(method)


def _plt():
    try:
        import matplotlib
    except ImportError:
        raise JaxmrtaError("figures need matplotlib: pip install 'jaxmrta[plot]'") from None

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def label(method: str, *, reference: bool = False) -> str:
    """The legend label of a method: the registry's, ``"centralized ..."`` for a
    ``reference`` (a centralized method in a decentralized figure)."""
    return REFERENCE + method_label(method) if reference else method_label(method)


def grouped_boxplot(ax, rows, x: str, measure: str, methods, *, xs=None, log=False,
                    ylabel: str = "", colours: dict | None = None,
                    labels: dict | None = None):
    """Box plots of ``measure`` per value of ``x`` (a row key, or a function of a row), one
    box per method side by side; outliers as ``+`` like the thesis's figures.  A method's
    colour is ``colours[m]``, else the registry's, else the colour cycle's; its legend label
    ``labels[m]``, else :func:`label`'s."""
    key = (lambda r: r.get(x)) if isinstance(x, str) else x
    ok = [r for r in rows if r.get("status") != Status.ERROR]
    if xs is None:
        xs = sorted({key(r) for r in ok if key(r) is not None})
    methods = [m for m in methods if any(r["method"] == m for r in ok)]
    width = 0.8 / max(len(methods), 1)
    own = _own_colours(methods)
    handles = []
    for n, m in enumerate(methods):
        data, pos = [], []
        for p, xv in enumerate(xs):
            v = stats.values([r for r in ok if r["method"] == m and _match(key(r), xv, r)], measure)
            if v.size:
                data.append(v)
                pos.append(p - 0.4 + width * (n + 0.5))
        if not data:
            continue
        color = (colours or {}).get(m) or own[m] or f"C{n}"
        bp = ax.boxplot(data, positions=pos, widths=width * 0.85, patch_artist=True,
                        manage_ticks=False, sym="+",
                        boxprops=dict(facecolor=color, alpha=0.5, edgecolor=color),
                        medianprops=dict(color="black"), whiskerprops=dict(color=color),
                        capprops=dict(color=color), flierprops=dict(markeredgecolor=color,
                                                                    markersize=4))
        handles.append((bp["boxes"][0], (labels or {}).get(m) or label(m)))
    ax.set_xticks(range(len(xs)))
    ax.set_xticklabels([_tick(v) for v in xs])
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel or measure)
    ax.grid(axis="y", alpha=0.3)
    return handles


def _match(value, xv, row) -> bool:
    # A centralized reference row (R_com None) belongs to every R_com position.
    return value == xv or (value is None and row.get("_broadcast"))


def _tick(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _legend(fig, handles):
    seen = {}
    for h, lab in handles:
        seen.setdefault(lab, h)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="upper center", ncol=min(len(seen), 5),
                   frameon=False)


def _methods(rows) -> list[str]:
    """The methods of ``rows`` in the registry's order, each method's variants after it, the
    unknown ones last, sorted."""
    return sorted({r["method"] for r in rows}, key=variants.order)


#: What the time panels show: the solve alone, or the solve and the kernels' evaluation.
TIME_MEASURES = {"solve": "time", "solve+evaluation": "time_with_evaluation"}
_TIME_LABELS = {"time": "execution time [s]",
                "time_with_evaluation": "execution time + evaluation [s]"}


def fig6_2(rows, time="time"):
    """Figure 6.2 (centralized methods against N), one row of panels per roadmap: (a) the trials
    per MDTA collision count (a stacked bar per N), (b) box plots of the time measure ``time``
    (:data:`TIME_MEASURES`, log scale) and (c) of the total travel distance, per N and method."""
    plt = _plt()
    roadmaps = sorted({r["roadmap"] for r in rows})
    fig, axes = plt.subplots(len(roadmaps), 3, figsize=(15, 4.2 * len(roadmaps)), squeeze=False)
    handles = []
    hist = stats.mdta_collision_histogram(rows)
    for row_axes, rm in zip(axes, roadmaps, strict=True):
        rs = [r for r in rows if r["roadmap"] == rm]
        Ns = sorted({r["n_robots"] for r in rs})
        top = max((max(hist[(rm, N)]["counts"]) for N in Ns if (rm, N) in hist), default=0)
        bottom = np.zeros(len(Ns))
        cmap = plt.get_cmap("viridis", top + 1)
        for c in range(top + 1):
            counts = np.array([hist.get((rm, N), {"counts": {}})["counts"].get(c, 0) for N in Ns])
            row_axes[0].bar(range(len(Ns)), counts, bottom=bottom, color=cmap(c), label=str(c))
            bottom += counts
        row_axes[0].set_xticks(range(len(Ns)))
        row_axes[0].set_xticklabels([str(N) for N in Ns])
        row_axes[0].set_ylabel("trials")
        row_axes[0].set_title(f"(a) MDTA collisions, {rm}")
        row_axes[0].legend(title="collisions", fontsize=7, ncol=2)
        handles += grouped_boxplot(row_axes[1], rs, "n_robots", time, _methods(rs), log=True,
                                   ylabel=_TIME_LABELS[time])
        row_axes[1].set_title(f"(b) {_TIME_LABELS[time][:-4]}, {rm}")
        handles += grouped_boxplot(row_axes[2], rs, "n_robots", "total_distance", _methods(rs),
                                   ylabel="total travel distance")
        row_axes[2].set_title(f"(c) total travel distance, {rm}")
        for ax in row_axes:
            ax.set_xlabel("number of robots N")
    _legend(fig, handles)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def fig6_3(rows, time="time"):
    """Figure 6.3 (centralized methods against the MDTA collisions, one roadmap and N): (a) the
    histogram of MDTA collision counts over trials, then per count (b) box plots of the time
    measure ``time`` (log scale), (c) the loss against MDTA of the graph-modification methods
    and (d) the edge removals and goal exchanges of MDTA+GM (:data:`stats.FIG6_3_GM
    <jaxmrta.study.stats.FIG6_3_GM>`)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    by_trial = stats.trial_level(rows)
    c = [r["mdta_collisions"] for t in by_trial.values() for r in t.values()
         if r.get("mdta_collisions") is not None]
    xs = list(range(max(c) + 1)) if c else []
    ax = axes[0, 0]
    counts = np.bincount(np.asarray(c, int), minlength=len(xs)) if c else np.zeros(0)
    ax.bar(xs, counts, color="#1f77b4")
    for xv, n in zip(xs, counts, strict=True):
        ax.text(xv, n, str(int(n)), ha="center", va="bottom", fontsize=8)
    ax.set_xlabel("number of collisions in MDTA")
    ax.set_ylabel("trials")
    ax.set_title("(a) MDTA collisions")
    key = "mdta_collisions"
    methods = _methods(rows)
    handles = grouped_boxplot(axes[0, 1], rows, key, time, methods, xs=xs, log=True,
                              ylabel=_TIME_LABELS[time])
    axes[0, 1].set_title(f"(b) {_TIME_LABELS[time][:-4]}")
    gm = [m for m in methods if _entry(m) is not None and _entry(m).planning == "gm"]
    handles += grouped_boxplot(axes[1, 0], rows, key, "loss", gm, xs=xs, ylabel="loss")
    axes[1, 0].set_title("(c) loss against MDTA")
    ax = axes[1, 1]
    mdta_gm = [dict(r, method="edge removals") for r in rows if r["method"] == stats.FIG6_3_GM]
    mdta_gm += [dict(r, method="goal exchanges", edge_removals=r.get("goal_exchanges"))
                for r in rows if r["method"] == stats.FIG6_3_GM]
    handles += grouped_boxplot(ax, mdta_gm, key, "edge_removals",
                               ["edge removals", "goal exchanges"], xs=xs, ylabel="count",
                               colours={"edge removals": "#17becf", "goal exchanges": "#bcbd22"})
    ax.set_title("(d) graph modification of MDTA+GM")
    for ax in axes.flat[1:]:
        ax.set_xlabel("number of collisions in MDTA")
    _legend(fig, handles)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _by_x(rows, x):
    """Rows for a decentralized figure: with ``x = "rcom"`` the centralized methods' rows
    (their R_com is None) are drawn at every radius."""
    return [r if is_decentralized(r["method"]) else dict(r, _broadcast=x == "rcom")
            for r in rows]


def _decentralized(rows, x, panels, title):
    """A decentralized figure (Figures 6.4 to 6.7): one box-plot panel per ``panels`` entry
    ``(measure, ylabel, log, decentralized only, tag)`` against ``x`` (``"n_robots"`` or
    ``"rcom"``), the centralized methods drawn as the reference (:func:`_by_x`), ``title`` below."""
    plt = _plt()
    rows = _by_x(rows, x)
    xs = sorted({r[x] for r in rows if r.get(x) is not None})
    cols = 2 if len(panels) == 4 else len(panels)
    rows_n = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(5.5 * cols, 4.2 * rows_n), squeeze=False)
    handles = []
    # the decentralized methods first, then the centralized ones as the references
    ordered = sorted(_methods(rows), key=lambda m: not is_decentralized(m))
    labels = {m: label(m, reference=not is_decentralized(m)) for m in ordered}
    for ax, (measure, ylabel, log, dec_only, tag) in zip(axes.flat, panels, strict=True):
        methods = [m for m in ordered if not dec_only or is_decentralized(m)]
        handles += grouped_boxplot(ax, rows, x, measure, methods, xs=xs, log=log, ylabel=ylabel,
                                   labels=labels)
        ax.set_title(f"({tag}) {ylabel}")
        ax.set_xlabel("number of robots N" if x == "n_robots" else "communication radius R_com")
    _legend(fig, handles)
    fig.suptitle(title, y=0.02, fontsize=9)
    fig.tight_layout(rect=(0, 0.04, 1, 0.92))
    return fig


def _main_panels(time="time"):
    return [(time, _TIME_LABELS[time], True, False, "a"),
            ("total_distance", "total travel distance", False, False, "b"),
            ("messages", "messages sent", True, True, "c")]


def _initial_panels(time="time"):
    return [("initial_total_distance", "initial total distance", False, True, "a"),
            ("goal_exchanges", "goal exchanges", False, True, "b"),
            ("initial_collisions", "potential collisions", False, True, "c"),
            ("edge_removals", "graph modifications", False, True, "d")]


def _subtitle(rows) -> str:
    rm = sorted({r["roadmap"] for r in rows})
    return ", ".join(rm)


def fig6_4(rows, time="time"):
    """Figure 6.4: (a) time (``time``, log scale), (b) total travel distance and (c) messages
    sent per N; the decentralized methods beside the centralized reference."""
    return _decentralized(rows, "n_robots", _main_panels(time), _subtitle(rows))


def fig6_5(rows, time="time"):
    """Figure 6.5: the decentralized methods' initial assignment per N: (a) its total distance,
    (b) goal exchanges, (c) its potential collisions, (d) graph modifications (edge removals)."""
    return _decentralized(rows, "n_robots", _initial_panels(time), _subtitle(rows))


def fig6_6(rows, time="time"):
    """Figure 6.6: the panels of :func:`fig6_4` per communication radius ``R_com`` (the
    centralized reference drawn at every radius)."""
    return _decentralized(rows, "rcom", _main_panels(time), _subtitle(rows))


def fig6_7(rows, time="time"):
    """Figure 6.7: the panels of :func:`fig6_5` per communication radius ``R_com``."""
    return _decentralized(rows, "rcom", _initial_panels(time), _subtitle(rows))


def _roadmap_title(spec: str) -> str:
    kind, _, arg = spec.partition(":")
    return os.path.basename(arg) if kind in ("movingai", "json") and arg else spec


#: The scaling layout's panels: (summary key, y label, log scale).
_SCALING_PANELS = (
    ("success", "success rate [%]", False),
    ("soc_ratio", "sum of costs / lower_bound", False),
    ("makespan_ratio", "makespan / makespan_lower_bound", False),
    ("solve_time", "solve time [s]", True),
)


def line_colours(methods) -> dict[str, str]:
    """A colour per method: the registry's, else one of matplotlib's ``tab10`` colours that
    no other method of ``methods`` has."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_hex

    own = _own_colours(methods)
    used = {c.lower() for c in own.values() if c}
    spare = [c for c in (to_hex(x) for x in plt.get_cmap("tab10").colors) if c not in used]
    out = {}
    for m in dict.fromkeys(methods):
        out[m] = own[m] or (spare.pop(0) if spare else "black")
    return out


def _own_colours(methods) -> dict:
    """The registry's colour of each of ``methods`` that is the first of its registered method
    (a variant listed after its method, or after another variant, gets ``None``)."""
    own, taken = {}, set()
    for m in dict.fromkeys(methods):
        entry, method = _entry(m), variants.registered(m)
        own[m] = entry.colour if entry is not None and method not in taken else None
        taken.add(method)
    return own


def scaling(rows, time="time"):
    """The ``scaling`` layout (module docstring); ``time`` is unused: the panel shows the
    solve's wall time (``solve_time``), the figure the multi-agent path-finding papers draw."""
    plt = _plt()
    entries = stats.scaling_summary(rows)
    roadmaps = sorted({e["roadmap"] for e in entries})
    fig, axes = plt.subplots(len(roadmaps), len(_SCALING_PANELS),
                             figsize=(4.6 * len(_SCALING_PANELS), 3.9 * len(roadmaps) + 0.8),
                             squeeze=False)
    order = _methods(rows)
    lines = list(dict.fromkeys((e["method"], e["rcom"]) for e in sorted(
        entries, key=lambda e: (order.index(e["method"]), e["rcom"] or 0))))
    radii = {m: [r for mm, r in lines if mm == m] for m, _ in lines}
    colours = line_colours([m for m, _ in lines])
    handles = []
    for row_axes, rm in zip(axes, roadmaps, strict=True):
        mine = [e for e in entries if e["roadmap"] == rm]
        Ns = sorted({e["n_robots"] for e in mine})
        for n, (method, rcom) in enumerate(lines):
            es = sorted((e for e in mine if (e["method"], e["rcom"]) == (method, rcom)),
                        key=lambda e: e["n_robots"])
            if not es:
                continue
            colour, marker = colours[method], "os^DvPX*"[n % 8]
            style = ("-", "--", ":", "-.")[radii[method].index(rcom) % 4]
            name = label(method) + (f" (R_com = {rcom:g})" if len(radii[method]) > 1 else "")
            for ax, (key, _, _) in zip(row_axes, _SCALING_PANELS, strict=True):
                if key == "success":
                    pts = [(e["n_robots"], 100 * e["success"]) for e in es if e["success"] is not None]
                    band = []
                else:
                    pts = [(e["n_robots"], e[key][1]) for e in es if e[key] is not None]
                    band = [(e["n_robots"], e[key][0], e[key][2]) for e in es if e[key] is not None]
                if not pts:
                    continue
                # Thinner lines over thicker ones: equal lines stay visible.
                (h,) = ax.plot(*zip(*pts, strict=True), style, marker=marker, color=colour,
                               markersize=max(7 - 1.2 * n, 3), linewidth=max(2.6 - 0.5 * n, 1),
                               label=name)
                if band:
                    x, lo, hi = zip(*band, strict=True)
                    ax.fill_between(x, lo, hi, color=colour, alpha=0.15, linewidth=0)
                handles.append((h, name))
        for ax, (key, ylabel, log) in zip(row_axes, _SCALING_PANELS, strict=True):
            if not ax.lines:
                ax.text(0.5, 0.5, "no run has this measure", ha="center", va="center",
                        transform=ax.transAxes, color="gray")
                log = False
            if log:
                ax.set_yscale("log")
            if key == "success":
                ax.set_ylim(-5, 105)
            ax.set_xticks(Ns)
            ax.set_xticklabels([str(N) for N in Ns], rotation=45 if len(Ns) > 6 else 0)
            ax.set_xlabel("number of robots N")
            ax.set_ylabel(ylabel)
            ax.set_title(f"{ylabel.split(' [')[0]}, {_roadmap_title(rm)}", fontsize=10)
            ax.grid(alpha=0.3, which="both" if log else "major")
    _legend(fig, handles)
    top = 1 - 0.55 / fig.get_size_inches()[1]
    fig.tight_layout(rect=(0, 0, 1, top))
    return fig


LAYOUTS = {"fig6_2": fig6_2, "fig6_3": fig6_3, "fig6_4": fig6_4, "fig6_5": fig6_5,
           "fig6_6": fig6_6, "fig6_7": fig6_7, "scaling": scaling}


def default_figures(config: dict) -> list[str]:
    """Layouts for a study that names none: by its shape (sizes, radii, methods):
    ``scaling`` for several N."""
    if len(config["robots"]) > 1:
        return ["scaling"]
    dec = any(is_decentralized(m) for m in config["methods"])
    if dec:
        return ["fig6_6", "fig6_7"] if len(config.get("rcom") or ()) > 1 else ["fig6_4", "fig6_5"]
    return ["fig6_2"] if len(config["robots"]) > 1 or len(config["roadmaps"]) > 1 else ["fig6_3"]


def draw(rows, layout: str, out_dir: str | os.PathLike, *, formats=("png", "pdf"),
         dpi: int = 130, time: str = "solve") -> list[str]:
    """Draw one layout from ``rows`` into ``out_dir/<layout>.<format>``; returns the paths.

    ``time``: a key of :data:`TIME_MEASURES`, what the time panels show ("solve", or
    "solve+evaluation" to add each trial's ``evaluation_time``).
    """
    if layout not in LAYOUTS:
        raise ConfigError(f"unknown figure {layout!r} (known: {', '.join(LAYOUTS)})")
    if time not in TIME_MEASURES:
        raise ConfigError(f"unknown figure time {time!r} (known: {', '.join(TIME_MEASURES)})")
    if not rows:
        return []
    plt = _plt()
    fig = LAYOUTS[layout](rows, time=TIME_MEASURES[time])
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for fmt in formats:
        path = os.path.join(os.fspath(out_dir), f"{layout}.{fmt}")
        fig.savefig(path, dpi=dpi, metadata=FIGURE_METADATA)
        paths.append(path)
    plt.close(fig)
    return paths


def figure_paths(config: dict, out_dir: str | os.PathLike, formats=("png", "pdf")) -> list[str]:
    """The files :func:`draw_study` may write for ``config`` into ``out_dir``."""
    return [os.path.join(os.fspath(out_dir), f"{layout}.{fmt}")
            for layout in config.get("figures") or default_figures(config) for fmt in formats]


def draw_study(rows, config: dict, out_dir, *, time: str = "solve") -> list[str]:
    """Every figure a study's config names (or :func:`default_figures`)."""
    paths = []
    for layout in config.get("figures") or default_figures(config):
        paths += draw(rows, layout, out_dir, time=time)
    return paths
