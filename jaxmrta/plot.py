"""Figures: the roadmap, starts, goals and trajectories (Figure 6.1), and an animation.

matplotlib is imported inside the functions (the ``plot`` extra).  Starts are green crosses,
goals blue stars, each trajectory a coloured line; the animation moves the robots one step per
frame and marks every collision of that step in red.  ``rcom`` (or a ``links`` callable) draws
communication links per step, for the decentralized methods.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from .errors import JaxmrtaError, PlanError
from .plan import Plan

#: Frames :func:`animate_plan` draws at most (one per time step): a longer plan is refused
#: before anything is drawn.
MAX_FRAMES: int = 2000

#: ``links(t, positions) -> [(i, k), ...]``: the robot pairs to join at step ``t``;
#: ``positions[i]`` is robot ``i``'s vertex, or ``-1`` when it has left (``"vanish"``).
LinksFn = Callable[[int, list[int]], Iterable[tuple[int, int]]]


def _as_plan(plan) -> Plan | None:
    if plan is None or isinstance(plan, Plan):
        return plan
    if isinstance(plan, Mapping):
        return Plan.from_json(plan)
    raise PlanError(f"expected a Plan or plan JSON, got {type(plan).__name__}")


def _pyplot():
    import matplotlib

    if os.environ.get("MPLBACKEND") is None and matplotlib.get_backend().lower() not in (
            "agg", "pdf", "svg", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _colours(N: int):
    plt = _pyplot()
    cmap = plt.get_cmap("tab20" if N > 10 else "tab10")
    return [cmap(i % cmap.N) for i in range(N)]


def draw_roadmap(ax, roadmap) -> None:
    """Edges in light grey, vertices as small dots.  A roadmap of grid cells (a MovingAI map,
    :func:`~jaxmrta.roadmap.grid`) is drawn with row 0 at the top, as the ``.map`` file and
    the MAPF tools show it."""
    from matplotlib.collections import LineCollection

    from .errors import RoadmapError
    from .gridmap import GridMap

    xy = roadmap.coords
    segs = xy[roadmap.edges] if roadmap.n_edges else np.zeros((0, 2, 2))
    ax.add_collection(LineCollection(segs, colors="0.8", linewidths=1.0, zorder=1))
    ax.scatter(xy[:, 0], xy[:, 1], s=6, c="0.6", zorder=2)
    ax.set_aspect("equal")
    ax.autoscale_view()
    try:
        GridMap.from_roadmap(roadmap)
        ax.invert_yaxis()
    except RoadmapError:
        pass  # a roadmap with real coordinates: y up
    ax.set_xticks([])
    ax.set_yticks([])


def plot_plan(instance, plan=None, ax=None, *, title: str | None = None):
    """Figure 6.1: roadmap, starts (green crosses), goals (blue stars), trajectories.

    The default title counts the colliding pairs of the plan's paths (Definition 1 under its
    semantics, :func:`jaxmrta.paths.collisions.collisions`), not the pairs the plan states.
    Returns the matplotlib ``Axes``.
    """
    plt = _pyplot()
    plan = _as_plan(plan)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    draw_roadmap(ax, instance.roadmap)
    xy = instance.roadmap.coords
    if plan is not None:
        colours = _colours(plan.n_robots)
        for i, path in enumerate(plan.paths):
            pts = xy[list(path)]
            ax.plot(pts[:, 0], pts[:, 1], "-", color=colours[i], linewidth=2, alpha=0.85,
                    zorder=3)
    s, g = xy[instance.starts], xy[instance.goals]
    ax.scatter(s[:, 0], s[:, 1], marker="x", c="green", s=60, zorder=4, label="robots")
    ax.scatter(g[:, 0], g[:, 1], marker="*", c="blue", s=90, zorder=4, label="goals")
    if title is None and plan is not None:
        from .paths.collisions import collisions

        title = (f"{plan.method}: total {plan.total_distance}, "
                 f"{len(collisions(plan.paths, plan.semantics))} colliding pairs")
    if title:
        ax.set_title(title)
    return ax


def save_plot(instance, plan, path: str | os.PathLike, *, title: str | None = None) -> None:
    """:func:`plot_plan` written to ``path`` (format from the suffix: png, pdf, svg)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    plot_plan(instance, plan, ax, title=title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def positions(plan: Plan, t: int, semantics: str | None = None) -> list[int]:
    """Each robot's vertex at ``t``; after arrival its goal (``"stay"``) or ``-1``
    (``"vanish"``, it has left the roadmap)."""
    semantics = plan.semantics if semantics is None else semantics
    out = []
    for p in plan.paths:
        if t < len(p):
            out.append(p[t])
        else:
            out.append(p[-1] if semantics == "stay" else -1)
    return out


def collisions_at(plan: Plan, t: int, semantics: str | None = None):
    """``(vertices, edges)`` where robots collide at step ``t``: shared vertices at ``t`` and
    edges swapped during ``(t-1, t)`` (Definition 1, by the host collision check
    :func:`jaxmrta.paths.collisions.collisions_at`)."""
    from .paths.collisions import collisions_at as _collisions_at

    semantics = plan.semantics if semantics is None else semantics
    return _collisions_at(plan.paths, t, semantics)


def rcom_links(coords: np.ndarray, rcom: float) -> LinksFn:
    """Links between robots at Euclidean distance at most ``rcom`` (Section 5.1), by the
    decentralized simulation's own neighbourhood rule (:func:`jaxmrta.decentral.comm.neighbourhoods`)."""
    from .decentral.comm import links as comm_links
    from .decentral.comm import neighbourhoods

    def links(t, pos):
        present = [v >= 0 for v in pos]
        return comm_links(neighbourhoods(coords, [max(v, 0) for v in pos], present, rcom))

    return links


def animate_plan(instance, plan, path: str | os.PathLike, *, rcom: float | None = None,
                 links: LinksFn | None = None, fps: float = 2.0,
                 semantics: str | None = None) -> None:
    """Write an animation (GIF through Pillow) of the robots moving one step per frame.

    Collisions of each step are marked in red (a red circle on the vertex, a red segment on a
    swapped edge).  ``links`` (or ``rcom``, Euclidean radius) draws communication links.

    Raises:
      JaxmrtaError: no plan, or a plan of more than :data:`MAX_FRAMES` time steps.
    """

    plan = _as_plan(plan)
    if plan is None:
        raise PlanError("an animation needs a plan")
    steps = max(len(p) for p in plan.paths)
    if steps > MAX_FRAMES:
        raise JaxmrtaError(f"the plan has {steps:,} time steps; an animation draws at most "
                           f"{MAX_FRAMES:,} frames (jaxmrta.plot.MAX_FRAMES); a still figure has "
                           "no such limit")
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    if links is None and rcom is not None:
        links = rcom_links(instance.roadmap.coords, rcom)
    xy = instance.roadmap.coords
    colours = _colours(plan.n_robots)
    T = steps
    fig, ax = plt.subplots(figsize=(6, 6))

    def frame(t):
        ax.clear()
        plot_plan(instance, plan, ax, title=f"{plan.method}: t = {t}")
        pos = positions(plan, t, semantics)
        if links is not None:
            for i, k in links(t, pos):
                a, b = xy[pos[i]], xy[pos[k]]
                ax.plot([a[0], b[0]], [a[1], b[1]], ":", color="0.3", linewidth=1, zorder=5)
        for i, v in enumerate(pos):
            if v >= 0:
                ax.scatter([xy[v, 0]], [xy[v, 1]], s=120, color=colours[i], edgecolors="k",
                           zorder=6)
        vertices, edges = collisions_at(plan, t, semantics)
        for v in vertices:
            ax.scatter([xy[v, 0]], [xy[v, 1]], s=400, facecolors="none", edgecolors="red",
                       linewidths=3, zorder=7)
        for u, v in edges:
            ax.plot([xy[u, 0], xy[v, 0]], [xy[u, 1], xy[v, 1]], "-", color="red", linewidth=4,
                    zorder=7)
        return []

    anim = FuncAnimation(fig, frame, frames=range(T), blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
