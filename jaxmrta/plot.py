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
from .semantics import Semantics

#: Frames :func:`animate_plan` draws at most (one per time step): a longer plan is refused
#: before anything is drawn.
MAX_FRAMES: int = 2000

#: Robots up to which a figure draws Figure 6.1's marker sizes (:func:`marks`).
FULL_SIZE_ROBOTS: int = 30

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


def marks(n_robots: int, n_vertices: int) -> dict:
    """Marker areas and line widths that keep a figure readable at its size: Figure 6.1's up
    to :data:`FULL_SIZE_ROBOTS` robots (and 2,500 vertices), then shrinking with the square
    root of the count, so that 2,000 robots on den520d stay apart."""
    r = min(1.0, (FULL_SIZE_ROBOTS / max(n_robots, 1)) ** 0.5)
    v = min(1.0, (2500 / max(n_vertices, 1)) ** 0.5)
    return {"start": max(60 * r, 2.0), "goal": max(90 * r, 3.0), "robot": max(120 * r, 4.0),
            "collision": max(400 * r, 20.0), "path": max(2 * r, 0.3),
            "path_alpha": 0.85 if r == 1 else 0.5, "vertex": max(6 * v, 0.2),
            "edge": max(1.0 * v, 0.2)}


def draw_roadmap(ax, roadmap) -> None:
    """Edges in light grey, vertices as small dots (both thinner on a large roadmap).  A
    roadmap of grid cells (a MovingAI map, :func:`~jaxmrta.inputs.roadmap.grid`) is drawn with row 0
    at the top, as the ``.map`` file and the MAPF tools show it."""
    from matplotlib.collections import LineCollection

    from .errors import RoadmapError
    from .inputs.gridmap import GridMap

    xy = roadmap.coords
    size = marks(1, roadmap.n_vertices)
    segs = xy[roadmap.edges] if roadmap.n_edges else np.zeros((0, 2, 2))
    ax.add_collection(LineCollection(segs, colors="0.8", linewidths=size["edge"], zorder=1))
    if roadmap.n_vertices <= 10_000:  # above, the edges show the roadmap
        ax.scatter(xy[:, 0], xy[:, 1], s=size["vertex"], c="0.6", zorder=2, linewidths=0)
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
    from matplotlib.collections import LineCollection

    draw_roadmap(ax, instance.roadmap)
    xy = instance.roadmap.coords
    size = marks(instance.n_robots, instance.roadmap.n_vertices)
    if plan is not None:
        ax.add_collection(LineCollection([xy[list(p)] for p in plan.paths],
                                         colors=_colours(plan.n_robots), linewidths=size["path"],
                                         alpha=size["path_alpha"], zorder=3))
    s, g = xy[instance.starts], xy[instance.goals]
    ax.scatter(s[:, 0], s[:, 1], marker="x", c="green", s=size["start"], zorder=4,
               linewidths=1 if size["start"] >= 20 else 0.5)
    ax.scatter(g[:, 0], g[:, 1], marker="*", c="blue", s=size["goal"], zorder=4,
               linewidths=0)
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
    fig.savefig(path, dpi=200 if instance.roadmap.n_vertices > 10_000 else None)
    plt.close(fig)


def positions(plan: Plan, t: int, semantics: Semantics | str | None = None) -> list[int]:
    """Each robot's vertex at ``t`` (:meth:`Semantics.position
    <jaxmrta.semantics.Semantics.position>`); after arrival its goal (``"stay"``) or ``-1``
    (``"vanish"``, it has left the roadmap)."""
    position = Semantics.parse(plan.semantics if semantics is None else semantics).position
    return [position(p, t) for p in plan.paths]


def collisions_at(plan: Plan, t: int, semantics: Semantics | str | None = None):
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
                 semantics: str | None = None, progress: bool = False) -> None:
    """Write an animation (GIF through Pillow) of the robots moving one step per frame.

    Collisions of each step are marked in red (a red circle on the vertex, a red segment on a
    swapped edge).  ``links`` (or ``rcom``, Euclidean radius) draws communication links.  The
    roadmap, trajectories, starts and goals are rendered once; each frame restores that
    background and draws only the robots, the collisions and the links on it (blitting), so a
    frame costs ``O(N)``, not the roadmap's size.  ``progress`` shows a progress bar (tqdm) of
    the frames on stderr.

    Raises:
      JaxmrtaError: no plan, a plan of more than :data:`MAX_FRAMES` time steps, or more than
        :data:`jaxmrta.limits.MAX_ANIMATED_POSITIONS` robot positions (robots x frames).
    """
    from .limits import MAX_ANIMATED_POSITIONS

    plan = _as_plan(plan)
    if plan is None:
        raise PlanError("an animation needs a plan")
    steps = max(len(p) for p in plan.paths)
    if steps > MAX_FRAMES:
        raise JaxmrtaError(f"the plan has {steps:,} time steps; an animation draws at most "
                           f"{MAX_FRAMES:,} frames (jaxmrta.plot.MAX_FRAMES); a still figure has "
                           "no such limit")
    if steps * plan.n_robots > MAX_ANIMATED_POSITIONS:
        raise JaxmrtaError(f"the plan has {plan.n_robots:,} robots over {steps:,} time steps "
                           f"({steps * plan.n_robots:,} positions); an animation draws at most "
                           f"{MAX_ANIMATED_POSITIONS:,} (jaxmrta.limits.MAX_ANIMATED_POSITIONS); "
                           "a still figure has no such limit")
    plt = _pyplot()
    from matplotlib.collections import LineCollection
    from PIL import Image

    if links is None and rcom is not None:
        links = rcom_links(instance.roadmap.coords, rcom)
    xy = np.asarray(instance.roadmap.coords)
    colours = np.asarray(_colours(plan.n_robots))
    size = marks(plan.n_robots, instance.roadmap.n_vertices)
    fig, ax = plt.subplots(figsize=(6, 6))
    plot_plan(instance, plan, ax, title="")
    robots = ax.scatter(xy[:1, 0], xy[:1, 1], s=size["robot"], edgecolors="k", zorder=6,
                        linewidths=0.5 if size["robot"] < 40 else 1)
    hits = ax.scatter(xy[:1, 0], xy[:1, 1], s=size["collision"], facecolors="none",
                      edgecolors="red", linewidths=3 if size["collision"] >= 100 else 1, zorder=7)
    swaps = LineCollection([], colors="red", linewidths=4, zorder=7)
    comm = LineCollection([], colors="0.3", linestyles=":", linewidths=1, zorder=5)
    ax.add_collection(swaps)
    ax.add_collection(comm)
    moving = (comm, robots, hits, swaps, ax.title)
    for artist in moving:
        artist.set_animated(True)  # left out of the background
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)  # roadmap, paths, starts, goals: once
    empty = np.zeros((0, 2))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, desc="frames", unit="frame", leave=False)
    frames = []
    try:
        for t in range(steps):
            fig.canvas.restore_region(background)
            ax.set_title(f"{plan.method}: t = {t}")
            pos = np.asarray(positions(plan, t, semantics))
            here = pos >= 0
            robots.set_offsets(xy[pos[here]] if here.any() else empty)
            robots.set_facecolors(colours[here])
            comm.set_segments([] if links is None else
                              [xy[[pos[i], pos[k]]] for i, k in links(t, pos.tolist())])
            vertices, edges = collisions_at(plan, t, semantics)
            hits.set_offsets(xy[list(vertices)] if len(vertices) else empty)
            swaps.set_segments([xy[[u, v]] for u, v in edges])
            for artist in moving:
                ax.draw_artist(artist)
            rgba = np.asarray(fig.canvas.buffer_rgba())
            frames.append(Image.fromarray(rgba[..., :3]).quantize(colors=255))
            if bar is not None:
                bar.update(1)
        frames[0].save(path, save_all=True, append_images=frames[1:], loop=0,
                       duration=int(round(1000 / fps)))
    finally:
        if bar is not None:
            bar.close()
        plt.close(fig)
