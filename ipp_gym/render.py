"""Pictures of a search: ground truth, belief mean and uncertainty, obstacles and the path.

Matplotlib with the Agg backend only (no screen needed). Used by the demo, the env's
``render()`` and the harness's reports.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ipp_gym.geometry import Box, Cylinder, Sphere


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _obstacle_patches(ax, world) -> None:
    from matplotlib.patches import Circle, Rectangle


    for ob in world.obstacles:
        if isinstance(ob, Box):
            lo, hi = ob.xy_extent()
            ax.add_patch(Rectangle(lo, *(hi - lo), fill=False, ec="k", lw=1.2, hatch="//"))
        elif isinstance(ob, Sphere):
            ax.add_patch(Circle(ob.center_m[:2], ob.radius_m, fill=False, ec="darkgreen", lw=1.2))
        elif isinstance(ob, Cylinder):
            ax.add_patch(Circle(ob.center_m, ob.radius_m, fill=False, ec="red" if not ob.opaque else "k",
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


_PATH_COLORS = ("tab:red", "tab:cyan", "tab:olive", "tab:pink", "tab:brown", "tab:purple")


def _target_outlines(ax, instance) -> None:
    from matplotlib.patches import Rectangle

    r = instance.grid.resolution
    for cells in instance.target_cells:
        c = instance.grid.centers[cells]
        lo = c.min(axis=0) - r / 2
        hi = c.max(axis=0) + r / 2
        ax.add_patch(Rectangle(lo, *(hi - lo), fill=False, ec="cyan", lw=1.0))


def search_figure(instance, belief, path: np.ndarray, shots: np.ndarray, title: str | None = None,
                  extra_paths: Sequence[np.ndarray] = ()):
    """The env's picture: belief mean (targets outlined in cyan) and uncertainty with the
    flown path, obstacles and shots (as the thesis's Figs. 5.4–5.7), and a 3D view of the
    path among the obstacles (Fig. 5.3)."""
    plt = _plt()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection


    grid = instance.grid
    extent = (grid.x_min, grid.x_max, grid.y_min, grid.y_max)
    fig = plt.figure(figsize=(14, 4.6), constrained_layout=True)
    panels = [
        ("belief mean", belief.mean_image(), "viridis", (0, 1)),
        ("variance" if hasattr(belief, "covariance") else "entropy [nats]", belief.uncertainty_image(), "magma", (None, None)),
    ]
    for k, (name, img, cmap, (vmin, vmax)) in enumerate(panels):
        ax = fig.add_subplot(1, 3, k + 1)
        im = ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=vmin, vmax=vmax)
        fig.colorbar(im, ax=ax, shrink=0.8)
        _obstacle_patches(ax, instance.world)
        _target_outlines(ax, instance)
        for j, pth in enumerate([path, *extra_paths]):
            if len(pth):
                color = _PATH_COLORS[j % len(_PATH_COLORS)]
                ax.plot(pth[:, 0], pth[:, 1], "-", color="w", lw=1.6)
                ax.plot(pth[:, 0], pth[:, 1], "-", color=color, lw=0.9)
                ax.plot(*pth[-1, :2], "^", color=color, ms=7, mec="w")
        if len(shots):
            ax.scatter(shots[:, 0], shots[:, 1], s=14, c="tab:orange", edgecolors="k", linewidths=0.4, zorder=3)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.set_title(name)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    for ob in instance.world.obstacles:
        if isinstance(ob, Box):
            lo, hi = ob.lower, ob.upper
            xs, ys, zs = [lo[0], hi[0]], [lo[1], hi[1]], [lo[2], hi[2]]
            faces = []
            for i in (0, 1):
                faces.append([(xs[i], ys[0], zs[0]), (xs[i], ys[1], zs[0]), (xs[i], ys[1], zs[1]), (xs[i], ys[0], zs[1])])
                faces.append([(xs[0], ys[i], zs[0]), (xs[1], ys[i], zs[0]), (xs[1], ys[i], zs[1]), (xs[0], ys[i], zs[1])])
                faces.append([(xs[0], ys[0], zs[i]), (xs[1], ys[0], zs[i]), (xs[1], ys[1], zs[i]), (xs[0], ys[1], zs[i])])
            ax3.add_collection3d(Poly3DCollection(faces, facecolor=(0.6, 0.6, 0.6, 0.35), edgecolor="k", lw=0.3))
        elif isinstance(ob, (Sphere, Cylinder)):
            u = np.linspace(0, 2 * np.pi, 24)
            if isinstance(ob, Sphere):
                v = np.linspace(0, np.pi, 12)
                x = ob.center_m[0] + ob.radius_m * np.outer(np.cos(u), np.sin(v))
                y = ob.center_m[1] + ob.radius_m * np.outer(np.sin(u), np.sin(v))
                z = ob.center_m[2] + ob.radius_m * np.outer(np.ones_like(u), np.cos(v))
                color = (0.1, 0.5, 0.1, 0.35)
            else:
                zz = np.array([ob.z_min, ob.z_max])
                x = ob.center_m[0] + ob.radius_m * np.outer(np.cos(u), np.ones(2))
                y = ob.center_m[1] + ob.radius_m * np.outer(np.sin(u), np.ones(2))
                z = np.outer(np.ones_like(u), zz)
                color = (0.9, 0.2, 0.2, 0.15) if not ob.opaque else (0.5, 0.5, 0.5, 0.35)
            ax3.plot_surface(x, y, z, color=color, lw=0)
    for j, pth in enumerate([path, *extra_paths]):
        if len(pth):
            ax3.plot(pth[:, 0], pth[:, 1], pth[:, 2], "-", color=_PATH_COLORS[j % len(_PATH_COLORS)], lw=1.2)
    if len(shots):
        ax3.scatter(shots[:, 0], shots[:, 1], shots[:, 2], s=10, c="tab:orange", depthshade=False)
    b = instance.world.bounds
    ax3.set_xlim(b.x_min, b.x_max)
    ax3.set_ylim(b.y_min, b.y_max)
    ax3.set_zlim(0, b.z_max)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("3D path")
    if title:
        fig.suptitle(title)
    return fig
