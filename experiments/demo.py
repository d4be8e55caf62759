"""A short scripted flight that writes a belief-map PNG: ``ipp-gym demo``; with
``--video PATH`` an mp4 of an env episode (:func:`video`).

Random sampling (Alg. 7: straight legs to random reachable points at the reference speed,
shots at the sensor frequency) over the scenario, its readings simulated from the ground truth and fused into the
scenario's belief map. No planner, no environment: it exercises the core models end to
end. (A later harness command replaces it as the main job.)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ipp_gym.config import ConfigError
from ipp_gym.render import belief_figure, save_figure
from ipp_gym.scenario import build


def random_waypoints(instance, rng, max_tries: int = 200) -> np.ndarray:
    """Random sampling (Alg. 7): each next waypoint is a uniformly drawn point of the flight
    volume that the UAV can reach in a straight line without contact; enough of them to
    spend the budget."""
    w = instance.world
    b = w.bounds
    need = instance.budget_s * instance.config.flight.speed_mps
    pts = [instance.start_m.copy()]
    length = 0.0
    while length < need:
        lo = np.array([b.x_min, b.y_min, w.min_height_m])
        hi = np.array([b.x_max, b.y_max, w.max_height_m])
        cand = lo + rng.random((max_tries, 3)) * (hi - lo)
        ok = w.points_visible_from(pts[-1], cand)
        if not ok.any():
            raise RuntimeError(f"no reachable point from {pts[-1]} in {max_tries} draws")
        nxt = cand[np.flatnonzero(ok)[0]]
        length += float(np.linalg.norm(nxt - pts[-1]))
        pts.append(nxt)
    return np.array(pts)


def fly_straight(instance, waypoints: np.ndarray, rng, speed: float | None = None):
    """Fly straight legs within the budget; return (path, shot poses, metric curve)."""
    speed = speed or instance.config.flight.speed_mps
    belief = instance.new_belief()
    period = instance.sensor.period_s
    t_next = period
    t = 0.0
    poses, curve = [], [(0.0, instance.metrics(belief))]
    flown = [waypoints[0]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        leg = float(np.linalg.norm(b - a))
        if leg == 0:
            continue
        end_t = t + leg / speed
        while t_next <= min(end_t, instance.budget_s):
            pose = a + (b - a) * (t_next - t) / (end_t - t)
            shot = instance.sensor.shot(pose, instance.grid, instance.world, instance.obstacle_mask)
            belief.update(instance.sensor.measure(shot, instance.truth, rng, targets=instance.target_cells))
            poses.append(pose)
            curve.append((t_next, instance.metrics(belief)))
            t_next += period
        if end_t >= instance.budget_s:
            flown.append(a + (b - a) * (instance.budget_s - t) / (end_t - t))
            break
        flown.append(b)
        t = end_t
    return belief, np.array(flown), np.array(poses), curve


def main(scenario: str = "people_one_side", out: str = "out/demo", seed: int = 0) -> int:

    try:
        instance = build(scenario, seed)
    except ConfigError as exc:
        print(exc)
        return 2
    rng = np.random.default_rng(seed)
    belief, path, poses, curve = fly_straight(instance, random_waypoints(instance, rng), rng)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    final = curve[-1][1]
    title = (f"{instance.config.name}: random sampling, {instance.budget_s:g} s, {len(poses)} shots, "
             f"RSE {curve[0][1]['rse']:.2f} → {final['rse']:.2f}")
    png = out_dir / f"{instance.config.name}_seed{seed}.png"
    save_figure(belief_figure(instance, belief, path, poses, title), png)
    with open(out_dir / f"{instance.config.name}_seed{seed}.json", "w") as fh:
        json.dump([{"t_s": t, **m} for t, m in curve], fh, indent=1)
    print(title)
    print(f"wrote {png}")
    return 0


def video(path: str, scenario: str = "people_one_side", agent: str = "random", seed: int = 0,
          fps: float | None = None, n_waypoints: int = 2, max_steps: int = 500) -> int:
    """Fly one episode of :class:`~ipp_gym.envs.search.SearchEnv` on ``scenario`` with
    ``agent`` (any agent name the registry knows) and write it to ``path`` as an mp4, one
    frame per decision plus the first (the env's ``rgb_array`` frame: belief mean,
    uncertainty, the path so far, the shots), through Gymnasium's ``RecordVideo`` (the
    ``video`` extra: moviepy, imageio-ffmpeg). Returns the number of frames written."""
    import shutil
    import tempfile

    try:
        from gymnasium.wrappers import RecordVideo
        import moviepy  # noqa: F401
    except ImportError as exc:
        raise RuntimeError(f"ipp-gym demo --video needs the video extra (pip install 'ipp-gym[video]'): {exc}") from exc
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.envs.search import SearchEnv

    out = Path(path)
    if out.suffix.lower() != ".mp4":
        raise ValueError(f"--video must name an .mp4 file, got {path!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    base = SearchEnv(scenario, n_waypoints=n_waypoints, render_mode="rgb_array")
    with tempfile.TemporaryDirectory() as tmp:
        env = RecordVideo(base, video_folder=str(Path(tmp) / "video"), episode_trigger=lambda ep: ep == 0, name_prefix="episode",
                          fps=fps or base.metadata["render_fps"], disable_logger=True)
        pilot = make_agent(agent)
        obs, _ = env.reset(seed=seed)
        pilot.reset(base.planning_context(), seed)
        frames, steps, done = 1, 0, False
        while not done and steps < max_steps and not getattr(pilot, "finished", False):
            obs, _, term, trunc, _ = env.step(pilot.act(obs, base.planning_context()))
            frames += 1
            steps += 1
            done = term or trunc
        env.close()  # writes the file
        written = sorted((Path(tmp) / "video").glob("*.mp4"))
        if not written:
            raise RuntimeError("RecordVideo wrote no file")
        shutil.move(str(written[0]), out)
    return frames
