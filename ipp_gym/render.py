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
                  title: str | None = None, t_s: float = 0.0):
    """A three-panel figure: ground truth (at ``t_s`` [s] where people walk), belief mean,
    uncertainty — with obstacles, the flown path (line) and the measurement poses (dots)."""
    plt = _plt()
    grid = instance.grid
    extent = (grid.x_min, grid.x_max, grid.y_min, grid.y_max)
    panels = [
        ("ground truth", grid.to_image(instance.truth_at(t_s)), "viridis", (0, 1)),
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


def _target_outlines(ax, instance, t_s: float = 0.0) -> None:
    from matplotlib.patches import Rectangle

    r = instance.grid.resolution
    for cells in instance.targets_at(t_s):
        c = instance.grid.centers[cells]
        lo = c.min(axis=0) - r / 2
        hi = c.max(axis=0) + r / 2
        ax.add_patch(Rectangle(lo, *(hi - lo), fill=False, ec="cyan", lw=1.0))


def search_figure(instance, belief, path: np.ndarray, shots: np.ndarray, title: str | None = None,
                  extra_paths: Sequence[np.ndarray] = (), t_s: float = 0.0):
    """The env's picture: belief mean (targets outlined in cyan, where they are at ``t_s``
    [s] if they walk) and uncertainty with the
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
        _target_outlines(ax, instance, t_s)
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


# ---------------------------------------------------------------------- fast frames
#: pixels per metre of the env's frames
FRAME_PX_PER_M = 10.0
_FRAME_PATH_BGR = ((40, 40, 230), (230, 200, 40), (40, 180, 120), (200, 90, 220), (40, 110, 160), (160, 60, 120))


def _colormap(img: np.ndarray, cv_map: int, vmax: float | None = None) -> np.ndarray:
    import cv2

    top = float(np.nanmax(img)) if vmax is None else float(vmax)
    u8 = np.clip(np.nan_to_num(img) / (top if top > 0 else 1.0) * 255.0, 0, 255).astype(np.uint8)
    return cv2.applyColorMap(u8, cv_map)


def frame(instance, belief, paths: Sequence[np.ndarray], shots: np.ndarray, title: str = "",
          t_s: float = 0.0) -> np.ndarray:
    """The env's ``rgb_array`` frame, drawn with OpenCV (a few milliseconds, against about a
    second for :func:`search_figure`): two panels, belief mean (viridis, 0–1, targets
    outlined in cyan) and uncertainty (magma, 0 to its maximum), each with the obstacles'
    footprints (grey), the paths so far (one colour per UAV, its current position a filled
    circle) and the shots (orange dots), and ``title`` above. North (+y) is up. People who
    walk are outlined where they are at ``t_s`` [s].

    Returns:
        uint8 (H, W, 3) RGB.
    """
    import cv2

    grid = instance.grid
    s = FRAME_PX_PER_M
    w = int(round((grid.x_max - grid.x_min) * s))
    h = int(round((grid.y_max - grid.y_min) * s))

    def px(xy: np.ndarray) -> np.ndarray:
        xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
        u = (xy[:, 0] - grid.x_min) * s
        v = (grid.y_max - xy[:, 1]) * s  # image rows grow southwards
        return np.round(np.stack([u, v], axis=1)).astype(np.int32)

    mean = np.flipud(belief.mean_image())
    unc = np.flipud(belief.uncertainty_image())
    panels = [_colormap(np.clip(mean, 0, 1), cv2.COLORMAP_VIRIDIS, 1.0), _colormap(unc, cv2.COLORMAP_MAGMA)]
    out = []
    r = grid.resolution
    for k, img in enumerate(panels):
        p = cv2.resize(img, (w, h), interpolation=cv2.INTER_NEAREST)
        for ob in instance.world.obstacles:
            if isinstance(ob, Box):
                lo, hi = ob.xy_extent()
                a, b = px([lo[0], hi[1]])[0], px([hi[0], lo[1]])[0]
                cv2.rectangle(p, tuple(int(x) for x in a), tuple(int(x) for x in b), (170, 170, 170), -1)
                cv2.rectangle(p, tuple(int(x) for x in a), tuple(int(x) for x in b), (30, 30, 30), 1)
            elif isinstance(ob, (Sphere, Cylinder)):
                c = px(ob.center_m[:2])[0]
                color = (60, 60, 220) if isinstance(ob, Cylinder) and not ob.opaque else (60, 140, 60)
                cv2.circle(p, (int(c[0]), int(c[1])), int(round(ob.radius_m * s)), color, 1, cv2.LINE_AA)
        if k == 0:
            for cells in instance.targets_at(t_s):
                c = grid.centers[cells]
                a, b = px([c[:, 0].min() - r / 2, c[:, 1].max() + r / 2])[0], px([c[:, 0].max() + r / 2, c[:, 1].min() - r / 2])[0]
                cv2.rectangle(p, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), (255, 255, 0), 1)
        for j, pth in enumerate(paths):
            pth = np.asarray(pth, dtype=float).reshape(-1, 3)
            if not len(pth):
                continue
            color = _FRAME_PATH_BGR[j % len(_FRAME_PATH_BGR)]
            q = px(pth)
            cv2.polylines(p, [q.reshape(-1, 1, 2)], False, (255, 255, 255), 3, cv2.LINE_AA)
            cv2.polylines(p, [q.reshape(-1, 1, 2)], False, color, 1, cv2.LINE_AA)
            cv2.circle(p, (int(q[-1, 0]), int(q[-1, 1])), 5, color, -1, cv2.LINE_AA)
            cv2.circle(p, (int(q[-1, 0]), int(q[-1, 1])), 5, (255, 255, 255), 1, cv2.LINE_AA)
        shots = np.asarray(shots, dtype=float).reshape(-1, 3)
        for q in px(shots) if len(shots) else ():
            cv2.circle(p, (int(q[0]), int(q[1])), 2, (0, 140, 255), -1)
        label = "belief mean" if k == 0 else "uncertainty"
        (tw, th), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)
        cv2.rectangle(p, (2, 2), (10 + tw, 10 + th), (30, 30, 30), -1)
        cv2.putText(p, label, (6, 6 + th), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        out.append(p)
    gap = np.full((h, 6, 3), 255, np.uint8)
    body = np.concatenate([out[0], gap, out[1]], axis=1)
    head = np.full((24, body.shape[1], 3), 255, np.uint8)
    if title:
        cv2.putText(head, title, (6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
    img = np.concatenate([head, body], axis=0)
    if img.shape[0] % 2 or img.shape[1] % 2:  # even sizes, as video encoders want
        img = np.pad(img, ((0, img.shape[0] % 2), (0, img.shape[1] % 2), (0, 0)), constant_values=255)
    return np.ascontiguousarray(img[..., ::-1])  # BGR → RGB


class HumanViewer:
    """``render_mode="human"``: a matplotlib window showing the frames as they come. On a
    non-interactive backend (no screen, e.g. Agg) it draws into the figure and shows
    nothing, so the same code runs headless."""

    def __init__(self, title: str, fps: float) -> None:
        import matplotlib

        import matplotlib.pyplot as plt

        self._plt = plt
        self._interactive = matplotlib.get_backend().lower() not in {
            "agg", "pdf", "ps", "svg", "cairo", "template", "module://matplotlib_inline.backend_inline"}
        self._fig, self._ax = plt.subplots(num=title, clear=True)
        self._ax.set_axis_off()
        self._im = None
        self._pause = 1.0 / max(float(fps), 1e-3)

    def show(self, rgb: np.ndarray) -> None:
        if self._im is None:
            self._im = self._ax.imshow(rgb)
            self._fig.tight_layout()
        else:
            self._im.set_data(rgb)
        if self._interactive:
            self._plt.pause(self._pause)
        else:
            self._fig.canvas.draw()

    def close(self) -> None:
        self._plt.close(self._fig)
