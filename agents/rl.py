"""Learned policies (stable-baselines3) behind the one Agent interface.

An RL agent is an agent config like any other (``configs/agents/ppo.yaml``)::

    kind: agent
    name: ppo
    type: ppo                      # ppo | sac | a2c | td3 (ipp_gym.agents.registry.AGENT_TYPES)
    params:
      checkpoint: models/ppo_people_one_side.zip   # what the agent loads and flies
      train:                                        # what `ipp-gym train` does (TrainSettings)
        env_id: ipp_gym/Search-v0
        total_timesteps: 30000
        ...

``ipp-gym train CONFIG`` trains with ``params.train`` (:func:`ipp_gym.agents.rl_train.train`); the
harness builds the agent with ``params.checkpoint`` and flies it beside the planners. The
agent acts deterministically (the policy's mean action) and never reads the planning
context's belief, world or sensor: with the ``waypoint`` action (one target point per
decision, the default) it uses only ``context.position``, ``context.mapping`` and
``context.n_waypoints`` to express that point as the env's straight leg, exactly as the
training wrapper (:class:`ipp_gym.agents.rl_env.WaypointActions`) did (the action settings,
``min_leg_m`` included, travel inside the checkpoint as ``model.ipp_gym_action``).

This module imports neither torch nor SB3 at import time, so configs validate (and
``ipp_gym.agents.registry`` resolves ``type: ppo``) on a core install; building an agent or
training needs the ``rl`` extra.
"""

from __future__ import annotations

import contextlib
import os
import sys
import types
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ipp_gym.agents.base import straight_leg_action
from ipp_gym.agents.safety import shield_action
from ipp_gym.agents.rl_env import leg_action
from ipp_gym.resources import shipped_model

__all__ = ["ALGORITHMS", "ON_POLICY", "OFF_POLICY", "PolicySettings", "RewardSettings", "TrainSettings",
           "TeamTrainSettings",
           "SB3Params", "SB3Agent", "PPOAgent", "SACAgent", "A2CAgent", "TD3Agent", "resolve_path",
           "require_rl"]

ON_POLICY = ("ppo", "a2c")
OFF_POLICY = ("sac", "td3")
ALGORITHMS = ON_POLICY + OFF_POLICY


def require_rl() -> None:
    """Raise a clear ImportError when the ``rl`` extra (torch, SB3) is missing."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            "learned policies need the rl extra: install torch==2.13.0 first, then "
            "pip install -e '.[rl]' (or IPP_GYM_EXTRAS=dev,rl bash scripts/setup.sh)"
        ) from exc


def resolve_path(path: str | os.PathLike[str]) -> Path:
    """A checkpoint path: absolute as is; relative against the working directory if it
    exists there, else ``models/<file>`` as the shipped policy (package data, so the shipped
    agent configs work from anywhere and from an installed wheel)."""
    from ipp_gym.configio import path_exists

    p = Path(path).expanduser()
    if p.is_absolute() or path_exists(p):
        return p
    try:
        return shipped_model(p) or p
    except (OSError, ValueError):  # a name no file system holds (too long, a NUL): not a shipped model
        return p


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class PolicySettings(_Model):
    """The network: :class:`ipp_gym.agents.rl_policy.BeliefExtractor`, then SB3's MLP heads."""

    cnn_channels: tuple[int, ...] = Field((16, 32, 32), min_length=1, max_length=5,
                                          description="channels of the 3x3 conv + 2x2 max-pool blocks")
    cnn_features: int = Field(128, ge=1, le=4096, description="width of the linear layer after the CNN")
    vector_features: int = Field(32, ge=0, le=1024, description="width of the MLP over pose+budget (0: raw)")
    net_arch: tuple[int, ...] = Field((128, 128), description="hidden layers of the policy and value/Q heads")
    activation: Literal["relu", "tanh"] = "relu"
    share_features_extractor: bool | None = Field(
        None, description="one extractor for actor and critic (default: SB3's, true on-policy, false off-policy)")
    log_std_init: float | None = Field(None, ge=-5, le=2, description="initial log std of the Gaussian (ppo, a2c, sac)")


class RewardSettings(_Model):
    """The learner's reward (see :class:`ipp_gym.agents.rl_env.TrainingReward`)."""

    kind: Literal["env", "rse"] = Field("env", description="env: the env's 5.1 reward; rse: the step's RSE drop")
    scale: float = Field(1.0, gt=0, description="multiplies the reward")
    collision_penalty: float = Field(0.0, ge=0, description="(rse) subtracted when a step ends in contact")
    budget_end: Literal["terminal", "truncated"] = Field(
        "terminal", description="the spent budget as a terminal state (the budget is observed) or a time-limit cut")


class TrainSettings(_Model):
    """What ``ipp-gym train`` does. Seeds: the model's (``seed``), the training episodes'
    (``train_seed_start + i + k·n_envs`` for worker ``i``'s ``k``-th episode) and the held-out
    evaluation's (``eval_seeds``, all below ``train_seed_start``) are disjoint sets."""

    algo: Literal["ppo", "sac", "a2c", "td3"] = Field(description="the SB3 algorithm (set by the agent type)")
    env_id: str = Field("ipp_gym/Search-v0", min_length=1, description="a registered env id")
    scenario: str | None = Field(None, description="scenario name or YAML path (default: the id's)")
    n_waypoints: int | None = Field(None, ge=1, le=10, description="env waypoints per action (default: the id's)")
    overrides: dict[str, Any] = Field(default_factory=dict, description="merged onto the scenario")
    action: Literal["waypoint", "native"] = Field(
        "waypoint", description="waypoint: one target point per action, flown straight; native: the env's action")
    min_leg_m: float = Field(0.0, ge=0, le=50, description="(waypoint) [m] shortest leg: nearer targets are pushed out")
    reward: RewardSettings = RewardSettings()
    n_envs: int = Field(2, ge=1, le=64, description="parallel envs (worker processes with subproc)")
    vec_env: Literal["subproc", "dummy"] = Field("subproc", description="subproc: one process per env")
    total_timesteps: int = Field(ge=1, description="env steps in all")
    seed: int = Field(0, ge=0, description="seeds torch, numpy and the model")
    train_seed_start: int = Field(100_000, ge=0, description="first training episode seed")
    eval_seeds: tuple[int, ...] = Field((1000, 1001, 1002, 1003, 1004), description="held-out evaluation seeds")
    eval_freq: int = Field(4096, ge=0, description="env steps between evaluations (0: at the end only)")
    checkpoint_freq: int = Field(4096, ge=0, description="env steps between checkpoints (0: none)")
    output_dir: str | None = Field(None, description="where runs go (default out/train/<agent name>)")
    learning_rate: float = Field(3e-4, gt=0, le=1)
    gamma: float = Field(0.99, gt=0, le=1)
    batch_size: int | None = Field(None, ge=1, description="minibatch (default: SB3's)")
    n_steps: int | None = Field(None, ge=1, description="(ppo, a2c) steps per env per update")
    n_epochs: int | None = Field(None, ge=1, description="(ppo) epochs per update")
    gae_lambda: float | None = Field(None, ge=0, le=1, description="(ppo, a2c)")
    ent_coef: float | str | None = Field(None, description="entropy coefficient ('auto' for sac)")
    buffer_size: int | None = Field(None, ge=1, description="(sac, td3) replay buffer")
    learning_starts: int | None = Field(None, ge=0, description="(sac, td3) random steps before learning")
    train_freq: int | None = Field(None, ge=1, description="(sac, td3) steps per env between updates")
    gradient_steps: int | None = Field(None, description="(sac, td3) gradient steps per update (-1: as many as steps)")
    action_noise_std: float | None = Field(None, ge=0, description="(td3, sac) Gaussian exploration noise")
    algo_kwargs: dict[str, Any] = Field(default_factory=dict, description="any other SB3 constructor argument")
    policy: PolicySettings = PolicySettings()
    torch_threads: int = Field(1, ge=1, le=64, description="torch/BLAS threads of the learner process")
    progress_bar: bool = Field(True, description="SB3's progress bar (tqdm + rich)")
    tensorboard: bool = Field(True, description="TensorBoard logs under <output_dir>/tb")

    @model_validator(mode="after")
    def _check(self) -> "TrainSettings":
        algo_only = {"n_steps": ON_POLICY, "n_epochs": ("ppo",), "gae_lambda": ON_POLICY,
                     "buffer_size": OFF_POLICY, "learning_starts": OFF_POLICY, "train_freq": OFF_POLICY,
                     "gradient_steps": OFF_POLICY, "action_noise_std": OFF_POLICY}
        for field, algos in algo_only.items():
            if getattr(self, field) is not None and self.algo not in algos:
                raise ValueError(f"{field} applies to {'/'.join(algos)}, not {self.algo}")
        if self.policy.log_std_init is not None and self.algo == "td3":
            raise ValueError("policy.log_std_init does not apply to td3 (a deterministic actor)")
        if isinstance(self.ent_coef, str) and not (self.algo == "sac" and self.ent_coef.startswith("auto")):
            raise ValueError(f"ent_coef {self.ent_coef!r}: a string ('auto') only for sac")
        if self.ent_coef is not None and self.algo == "td3":
            raise ValueError("ent_coef does not apply to td3")
        if len(set(self.eval_seeds)) != len(self.eval_seeds):
            raise ValueError("eval_seeds repeats a seed")
        if self.eval_seeds and max(self.eval_seeds) >= self.train_seed_start:
            raise ValueError(f"eval_seeds must lie below train_seed_start={self.train_seed_start} "
                             "(the training episodes use train_seed_start, train_seed_start+1, ...)")
        if self.algo == "ppo" and self.batch_size is not None:
            n_steps = self.n_steps or 2048
            if (n_steps * self.n_envs) % self.batch_size:
                raise ValueError(f"batch_size {self.batch_size} must divide n_steps·n_envs = {n_steps * self.n_envs}")
        return self

    def env_kwargs(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "n_waypoints": self.n_waypoints, "overrides": dict(self.overrides) or None}


class TeamTrainSettings(TrainSettings):
    """What ``ipp-gym train`` does for a team policy (``type: ppo_team``, :mod:`ipp_gym.agents.rl_team`):
    one PPO policy shared by every UAV of the multi-UAV env, trained through SuperSuit
    (each UAV is one of SB3's envs: ``n_envs`` copies of the team env × ``n_uavs`` UAVs)."""

    algo: Literal["ppo"] = "ppo"
    n_uavs: int = Field(2, ge=2, le=8, description="UAVs of the training team")
    start_spacing_m: float = Field(3.0, gt=0, le=50, description="distance between the UAVs' starts [m]")
    init_from: str | None = Field(None, description="a single-UAV PPO checkpoint to start from (warm start)")
    shield: bool = Field(True, description="replace legs that would touch something or a teammate "
                                           "(ipp_gym.agents.rl_team.shielded_action)")
    reward: RewardSettings = RewardSettings(kind="rse", collision_penalty=1.0)

    @model_validator(mode="after")
    def _team(self) -> "TeamTrainSettings":
        if self.reward.kind != "rse":
            raise ValueError("reward.kind: a team policy learns from the team map's RSE drop ('rse')")
        if self.action != "waypoint":
            raise ValueError("action: a team policy picks one waypoint per decision ('waypoint')")
        if self.reward.budget_end != "terminal":
            raise ValueError("reward.budget_end: the team env ends the episode at the budget ('terminal')")
        return self


class SB3Params(_Model):
    """Parameters of every SB3 agent (``params`` of a ``type: ppo|sac|a2c|td3`` config)."""

    ALGO: ClassVar[str | None] = None

    checkpoint: str | None = Field(None, description="the policy to load (.zip of model.save), for acting")
    deterministic: bool = Field(True, description="act with the policy's mean (true) or sample it")
    torch_threads: int = Field(1, ge=1, le=64, description="torch threads when acting")
    shield: bool = Field(False, description="check each action as the env will fly it and replace an unsafe one by "
                                            "the nearest safe leg (ipp_gym.agents.safety.shield_action); false: the "
                                            "policy as trained")
    train: TrainSettings | None = Field(None, description="what `ipp-gym train` does with this config")

    @model_validator(mode="before")
    @classmethod
    def _algo_from_type(cls, data: Any) -> Any:
        if cls.ALGO and isinstance(data, dict) and isinstance(data.get("train"), dict):
            train = dict(data["train"])
            train.setdefault("algo", cls.ALGO)
            data = {**data, "train": train}
        return data

    @model_validator(mode="after")
    def _algo_matches(self) -> "SB3Params":
        if self.ALGO and self.train is not None and self.train.algo != self.ALGO:
            raise ValueError(f"train.algo is {self.train.algo!r} but this agent type trains {self.ALGO!r}")
        # a config that only acts must name a policy that exists (one that trains writes it)
        from ipp_gym.configio import path_exists

        if self.checkpoint and self.train is None and not path_exists(resolve_path(self.checkpoint), file=True):
            raise ValueError(f"checkpoint {self.checkpoint[:200]!r} not found (looked at {str(resolve_path(self.checkpoint))[:200]}; "
                             "a relative path is tried against the working directory, then the shipped models/)")
        if self.checkpoint and self.train is None:
            _check_model_file(resolve_path(self.checkpoint))
        return self


def _check_model_file(path: Path) -> None:
    """At validation: the checkpoint reads as data (:func:`safe_custom_objects`) and, if
    shipped, is the bytes its record hashes (:func:`check_shipped_model`); a ValueError
    naming the file and the entry otherwise. Reading the entries resolves SB3's classes, so
    without the ``rl`` extra this waits for the load (which needs it anyway)."""
    import importlib.util

    if importlib.util.find_spec("stable_baselines3") is None:
        return
    try:
        check_shipped_model(path)
        safe_custom_objects(path)
    except UnsafeModelFile as exc:
        raise ValueError(f"unsafe model file: {exc}") from None


class SB3Agent:
    """A trained SB3 policy as an agent: loads ``params.checkpoint`` and acts with it."""

    name = "sb3"
    ALGO: ClassVar[str] = ""
    Params = SB3Params

    def __init_subclass__(cls, **kw) -> None:
        """A subclass that names its ``ALGO`` and no ``Params`` of its own gets the
        parameters that check ``train.algo`` against it."""
        super().__init_subclass__(**kw)
        if cls.ALGO and "Params" not in cls.__dict__:
            cls.Params = type(f"{cls.__name__}Params", (SB3Params,),
                              {"__annotations__": {"ALGO": ClassVar[str | None]}, "ALGO": cls.ALGO,
                               "__module__": cls.__module__})

    @classmethod
    def provenance_files(cls, params: dict) -> list[Path]:
        """The checkpoint a trial of this agent loads: the harness keys the trial on its
        hash (a retrained policy re-runs its trials)."""
        ckpt = (params or {}).get("checkpoint")
        return [resolve_path(ckpt)] if ckpt else []

    def __init__(self, params: SB3Params | None = None) -> None:
        self.params = params if params is not None else self.Params()
        require_rl()
        if not self.params.checkpoint:
            raise ValueError(f"agent type {self.ALGO!r} needs params.checkpoint (a .zip written by `ipp-gym train`)")
        self.path = resolve_path(self.params.checkpoint)
        if not self.path.is_file():
            raise FileNotFoundError(f"checkpoint {self.params.checkpoint!r} not found (looked at {self.path})")
        self.name = self.ALGO
        self.model = load_model(self.ALGO, self.path, torch_threads=self.params.torch_threads)
        self._act_dim = int(np.prod(self.model.action_space.shape))
        # how the policy's action becomes the env's, saved in the checkpoint by training
        self.action_settings = dict(getattr(self.model, "ipp_gym_action", None) or {"action": "waypoint", "min_leg_m": 0.0})
        self.n_shielded = 0

    def reset(self, context: Any, seed: int | None = None) -> None:
        self.n_shielded = 0  # actions the shield replaced this episode
        if not self.params.deterministic and seed is not None:
            import torch

            torch.manual_seed(int(seed))

    def act(self, observation: Any, context: Any) -> np.ndarray:
        action = self._policy_action(observation, context)
        if self.params.shield and context is not None:
            action, hit = shield_action(context, action)
            self.n_shielded += int(hit)
        return action

    def _policy_action(self, observation: Any, context: Any) -> np.ndarray:
        action, _ = self.model.predict(observation, deterministic=self.params.deterministic)
        action = np.asarray(action, dtype=np.float32).reshape(-1)
        if context is None:
            return action
        k = int(context.n_waypoints)
        if self._act_dim == 3 and self.action_settings.get("action", "waypoint") == "waypoint":
            # one target point: the straight leg with the env's waypoints, as in training
            return leg_action(context.position, action, context.mapping.low, context.mapping.high, k,
                              float(self.action_settings.get("min_leg_m", 0.0)))
        frame = self.action_settings.get("frame", "absolute")
        if self._act_dim == 3 and k > 1:
            # a one-waypoint policy in an env that takes k per action (the thesis's 3 control
            # points): its waypoint, flown as the straight leg through k evenly spaced ones
            from ipp_gym.envs import WaypointMapping

            m = context.mapping
            target = WaypointMapping(m.low, m.high, frame, np.asarray(context.position, dtype=float)).to_waypoints(
                np.clip(action, -1.0, 1.0))[-1]
            return np.clip(straight_leg_action(context, target), -1.0, 1.0)
        if self._act_dim != 3 * k:
            raise ValueError(f"policy {self.path.name} acts with {self._act_dim // 3} waypoints, the env takes {k}")
        if frame != getattr(context.mapping, "frame", "absolute"):
            # trained in another action frame (e.g. SearchSafeProcedural-v1's relative one): the
            # same waypoints, expressed in the frame of the env it flies in now
            from ipp_gym.envs import WaypointMapping

            m = context.mapping
            wps = WaypointMapping(m.low, m.high, frame, np.asarray(context.position, dtype=float)).to_waypoints(
                np.clip(action, -1.0, 1.0))
            return np.clip(m.at(context.position).to_action(wps), -1.0, 1.0)
        return action


def load_model(algo: str, path: str | os.PathLike[str], torch_threads: int | None = 1):
    """An SB3 model from ``path`` on the CPU, for acting (schedules replaced by constants, so
    a checkpoint loads across SB3 versions that pickle them differently)."""
    require_rl()
    import torch
    from stable_baselines3 import A2C, PPO, SAC, TD3

    if torch_threads:
        torch.set_num_threads(int(torch_threads))
    cls = {"ppo": PPO, "sac": SAC, "a2c": A2C, "td3": TD3}[algo]
    check_shipped_model(path)
    with _legacy_module_names():
        custom = safe_custom_objects(path)
        return cls.load(str(path), device="cpu", custom_objects=custom)


#: what acting never needs of a checkpoint's serialized entries, replaced without reading
#: them: schedules (SB3 cloudpickles them as code), the last rollout's observations,
#: episode buffers and the off-policy algorithms' exploration noise (training state)
_NOT_NEEDED = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0,
               "clip_range_vf": None, "_last_obs": None, "_last_original_obs": None, "_last_episode_starts": None,
               "ep_info_buffer": None, "ep_success_buffer": None, "action_noise": None}
#: functions a policy file's pickles may call (numpy's array, scalar and generator rebuilders)
_SAFE_FUNCTIONS = {("numpy._core.numeric", "_frombuffer"), ("numpy.core.numeric", "_frombuffer"),
                   ("numpy._core.multiarray", "scalar"), ("numpy.core.multiarray", "scalar"),
                   ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "_reconstruct"),
                   ("numpy.random._pickle", "__generator_ctor"), ("numpy.random._pickle", "__bit_generator_ctor"),
                   ("numpy.random._pickle", "__randomstate_ctor"),
                   ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"), ("copyreg", "_reconstructor")}
_SAFE_BUILTINS = {"dict", "list", "tuple", "set", "frozenset", "int", "float", "bool", "str", "bytes", "complex",
                  "slice", "object"}


class UnsafeModelFile(ValueError):
    """A checkpoint that holds something a policy file has no reason to hold, or a shipped one
    whose bytes are not the ones its record hashes."""


def _allowed_global(module: str, name: str):
    """The object ``module.name`` if a policy file may reference it, else None: numpy's
    rebuilders, plain builtins, and *classes* of spaces, torch modules and optimisers,
    SB3's policies, buffers and type aliases, and ipp-gym's policy networks. No function
    outside that list, nothing of os, subprocess, builtins.eval/exec, cloudpickle's code
    rebuilders."""
    import importlib

    if (module, name) in _SAFE_FUNCTIONS:
        return getattr(importlib.import_module(module), name)
    if module == "builtins":
        return getattr(__import__("builtins"), name) if name in _SAFE_BUILTINS else None
    if module == "agents.rl_policy":  # the shipped checkpoints' old name of ipp_gym.agents.rl_policy
        module = "ipp_gym.agents.rl_policy"
    roots = ("numpy", "gymnasium.spaces", "torch.nn", "torch.optim", "stable_baselines3", "collections",
             "ipp_gym.agents.rl_policy", "agents.rl_policy")
    if not any(module == r or module.startswith(r + ".") for r in roots):
        return None
    try:
        obj = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return None
    if not isinstance(obj, type):
        return None
    if module.startswith("stable_baselines3"):  # its policies, buffers and type aliases, not its loggers
        from stable_baselines3.common.buffers import BaseBuffer
        import enum
        import torch

        ok = issubclass(obj, (torch.nn.Module, BaseBuffer, enum.Enum)) or (issubclass(obj, tuple)
                                                                          and hasattr(obj, "_fields"))
        return obj if ok else None
    return obj


def _restricted_loads(data: bytes, where: str):
    import io
    import pickle

    class _Unpickler(pickle.Unpickler):
        def find_class(self, module, name):
            obj = _allowed_global(module, name)
            if obj is None:
                raise UnsafeModelFile(f"{where} references {module}.{name}, which a policy file has no reason "
                                      "to hold: refused, nothing of it was run (model files are data, see "
                                      "models/README.md)")
            return obj

    return _Unpickler(io.BytesIO(data)).load()


def safe_custom_objects(path: str | os.PathLike[str]) -> dict:
    """Every serialized entry of the SB3 checkpoint ``path``, for ``custom_objects``, so that
    SB3's own loader unpickles nothing: entries acting does not need are replaced
    (:data:`_NOT_NEEDED`), the rest (spaces, the policy class and its kwargs, buffer classes)
    are read with an unpickler that resolves only :func:`_allowed_global`'s names. The
    weights are tensors, read by SB3 with torch's ``weights_only``. Raises
    :class:`UnsafeModelFile` naming the file and the entry."""
    import base64
    import json
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data").decode())
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as exc:
        raise UnsafeModelFile(f"{path} is not an SB3 checkpoint (a zip with a JSON 'data' entry): {exc}") from exc
    out = dict(_NOT_NEEDED)
    for key, item in data.items():
        if key in out or not (isinstance(item, dict) and ":serialized:" in item):
            continue
        try:
            raw = base64.b64decode(str(item[":serialized:"]).encode())
        except ValueError as exc:
            raise UnsafeModelFile(f"{path}: entry {key!r} is not base64: {exc}") from exc
        try:
            out[key] = _restricted_loads(raw, f"{path}: entry {key!r}")
        except UnsafeModelFile:
            raise
        except Exception as exc:  # a malformed pickle is refused, not half-read
            raise UnsafeModelFile(f"{path}: entry {key!r} cannot be read safely: {type(exc).__name__}: {exc}") from exc
    return out


def check_shipped_model(path: str | os.PathLike[str]) -> None:
    """A shipped policy (a file of the package's ``models/``) must be the bytes its record
    (``models/<name>.json``, ``sha256``) hashes; raises :class:`UnsafeModelFile` naming the
    file otherwise. A user's own file is not checked here (it is read as data, above)."""
    import hashlib
    import json

    from ipp_gym.resources import models_root

    p = Path(path).resolve()
    root = Path(str(models_root())).resolve()
    if root not in p.parents:
        return
    record = p.with_suffix(".json")
    want = json.loads(record.read_text()).get("sha256") if record.is_file() else None
    if want is None:
        raise UnsafeModelFile(f"{p} is in the shipped models/ but has no record with its sha256 ({record.name})")
    got = hashlib.sha256(p.read_bytes()).hexdigest()
    if got != want:
        raise UnsafeModelFile(f"{p} is not the shipped file: its sha256 {got[:16]}… differs from the "
                              f"{want[:16]}… of {record.name}; refused")


@contextlib.contextmanager
def _legacy_module_names():
    """Checkpoints saved before ipp-gym 0.2 (the shipped ones among them) pickle their
    feature extractor as ``agents.rl_policy.BeliefExtractor``, from when ``agents`` was a
    top-level package. While one loads, that name points at ``ipp_gym.agents.rl_policy``
    (a stand-in ``agents`` parent only when no module of that name is imported: a user's own
    ``agents`` package is left in place); everything is restored afterwards."""
    from ipp_gym.agents import rl_policy

    saved = {name: sys.modules.get(name) for name in ("agents", "agents.rl_policy")}
    if saved["agents"] is None:
        sys.modules["agents"] = types.ModuleType("agents")
    sys.modules["agents.rl_policy"] = rl_policy
    try:
        yield
    finally:
        for name, mod in saved.items():
            if mod is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = mod


class PPOAgent(SB3Agent):
    ALGO = "ppo"


class SACAgent(SB3Agent):
    ALGO = "sac"


class A2CAgent(SB3Agent):
    ALGO = "a2c"


class TD3Agent(SB3Agent):
    ALGO = "td3"
