"""The features extractor of the learned policies (torch; imported only by ``ipp_gym.agents.rl*``).

SearchEnv's observation is a Dict: ``belief`` a ``(ny, nx, 3)`` uint8 image (mean,
uncertainty, obstacle mask), ``pose`` (3,) and ``budget`` (1,) in ``[-1, 1]`` / ``[0, 1]``.
SB3 transposes the image channels-first (``VecTransposeImage``) and scales it to ``[0, 1]``
before the extractor sees it. :class:`BeliefExtractor` runs a small CNN over the three belief
channels — 3 × 3 convolutions with 2 × 2 max-pooling, so a 40 × 40 map becomes 5 × 5 cells of
6 m with the layout kept (where the uncertain and the likely cells are matters, not just
how many) — and a small MLP over the pose and budget, and concatenates the two.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["BeliefExtractor"]


class BeliefExtractor(BaseFeaturesExtractor):
    """CNN over the belief image ⊕ MLP over pose and budget.

    Args:
        observation_space: the (transposed) Dict space with ``belief``, ``pose``, ``budget``.
        channels: output channels of each conv block (3 × 3 conv, ReLU, 2 × 2 max-pool).
        cnn_features: width of the linear layer after the convolutions.
        vector_features: width of the MLP over pose ⊕ budget (0: pass them through).
    """

    def __init__(self, observation_space: gym.spaces.Dict, channels: tuple[int, ...] = (16, 32, 32),
                 cnn_features: int = 128, vector_features: int = 32) -> None:
        img_space = observation_space["belief"]
        c, h, w = img_space.shape
        # the team policy's observation adds its nearest teammate (ipp_gym.agents.rl_team), last
        vec_keys = tuple(k for k in ("pose", "budget", "nearest") if k in observation_space.spaces)
        vec_dim = sum(int(observation_space[k].shape[0]) for k in vec_keys)
        out_vec = vector_features if vector_features > 0 else vec_dim
        super().__init__(observation_space, features_dim=cnn_features + out_vec)
        self.vec_keys = vec_keys
        layers: list[nn.Module] = []
        prev = c
        for ch in channels:
            layers += [nn.Conv2d(prev, ch, kernel_size=3, padding=1), nn.ReLU(), nn.MaxPool2d(2, ceil_mode=True)]
            prev = ch
        layers.append(nn.Flatten())
        self.cnn = nn.Sequential(*layers)
        with torch.no_grad():
            n_flat = self.cnn(torch.zeros(1, c, h, w)).shape[1]
        self.cnn_head = nn.Sequential(nn.Linear(n_flat, cnn_features), nn.ReLU())
        self.vec = nn.Sequential(nn.Linear(vec_dim, vector_features), nn.ReLU()) if vector_features > 0 else nn.Identity()

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        img = self.cnn_head(self.cnn(observations["belief"]))
        vec = self.vec(torch.cat([observations[k] for k in self.vec_keys], dim=1))
        return torch.cat([img, vec], dim=1)
