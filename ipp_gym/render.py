"""Pictures of a search: ground truth, belief mean and uncertainty, obstacles and the path.

Matplotlib with the Agg backend only (no screen needed). Used by the demo, the env's
``render()`` and the harness's reports.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _obstacle_patches(ax, world) -> None:
    from matplotlib.patches import Circle, Rectangle

    from ipp_gym.geometry import Box, Cylinder, Sphere

    for ob in world.obstacles:
        if isinstance(ob, Box):
            lo, hi = ob.xy_extent()
            ax.add_patch(Rectangle(lo, *(hi - lo), fill=False, ec="k", lw=1.2, hatch="//"))
        elif isinstance(ob, Sphere):
            ax.add_patch(Circle(ob.center[:2], ob.radius, fill=False, ec="darkgreen", lw=1.2))
        elif isinstance(ob, Cylinder):
            ax.add_patch(Circle(ob.center_xy, ob.radius, fill=False, ec="red" if not ob.opaque else "k",
                                lw=1.2, ls="--" if not ob.opaque else "-"))


def belief_figure(instance, belief, path: np.ndarray | None = None, shots: np.ndarray | None = None,
                  title: str | None = None):
    """A three-panel figure: ground truth, belief mean, uncertainty — with obstacles, the
    flown path (line) and the measurement poses (dots)."""
    plt = _plt()
    grid = instance.grid
    extent = (grid.x_min, grid.x_max, grid.y_min, grid.y_max)
    panels = [
        ("ground truth", grid.to_image(instance.truth), "viridis", (0, 1)),
        ("belief mean", belief.mean_image(), "viridis", (0, 1)),
        ("variance" if hasattr(belief, "covariance") else "entropy [nats]", belief.uncertainty_image(), "magma", None),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.4), constrained_layout=True)
    for ax, (name, img, cmap, lim) in zip(axes, panels):
        im = ax.imshow(img, origin="lower", extent=extent, cmap=cmap,
                       vmin=None if lim is None else lim[0], vmax=None if lim is None else lim[1])
        fig.colorbar(im, ax=ax, shrink=0.85)
        _obstacle_patches(ax, instance.world)
        if path is not None and len(path):
            ax.plot(path[:, 0], path[:, 1], "-", color="w", lw=1.5)
            ax.plot(path[:, 0], path[:, 1], "-", color="tab:red", lw=0.8)
        if shots is not None and len(shots):
            ax.scatter(shots[:, 0], shots[:, 1], s=14, c="tab:orange", edgecolors="k", linewidths=0.4, zorder=3)
        ax.set_title(name)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    if title:
        fig.suptitle(title)
    return fig


def figure_to_rgb(fig) -> np.ndarray:
    """Render a figure to an (H, W, 3) uint8 array and close it."""
    plt = _plt()
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return rgb


def save_figure(fig, path) -> None:
    plt = _plt()
    fig.savefig(path, dpi=110)
    plt.close(fig)
