"""The two networks of the thesis on the Table 5.4 state (n, 212, 3).

* :class:`DQNNet` - Fig 5.36 (5.8.2): a per-point fully connected reduction ``FC(3 -> 1)`` turns
  ``(n, 212, 3)`` into ``(n, 212, 1)`` -> ``(n, 212)``; three blocks ``FC + BatchNorm1d + ReLU``;
  a last ``FC`` to the 4 action values.
* :class:`PolicyNet` - Fig 5.32 (5.7.1): the same per-point reduction to ``(n, 212)``; three blocks
  ``FC + LeakyReLU``; a last ``FC`` to the 7 pose values ``[x, y, z, qx, qy, qz, qw]``.

The hidden widths are not given in the thesis (the figures only show the layer types): 256, 128,
64 by default. ``coord_scale`` multiplies the x, y columns before the first layer (default
1 / 25 m, the laser range) - an input normalisation the thesis does not mention; ``1.0`` gives the
raw metres. The flag column is left as is. :class:`PolicyNet` also de-normalises its outputs with
the training targets' mean / std (buffers ``out_mean`` / ``out_std``): the last FC learns
standardised poses, ``forward`` returns metres and quaternion values (not in the thesis, which
regressed raw values with 5000 epochs at lr 1e-4).

``mask_padding`` (PolicyNet default True, DQNNet default False = thesis) zeroes the padding rows
inside the network (x, y times the flag): ~600 constant inputs of 500 m (x coord_scale) act like
huge biases whose Adam updates swamp the signal - measured: without it the policy network does
not fit even a linear goal = f(first detection) in 40 epochs; the state itself stays Table 5.4.

Note: the per-point reduction maps each point to one scalar ``w1 x + w2 y + w3 f + b``, so the
network sees one projection of every point, not x and y separately - a limit of the thesis
architecture for regressing a goal position. Option beside it: ``reduction="flatten"`` feeds all
636 values to the first FC (``PolicyNet`` / ``DQNNet`` argument, checkpoint config).
"""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from social_active_perception.learning.state import STATE_SHAPE


class PointReduction(nn.Module):
    """``FC(3 -> 1)`` applied to every point: (n, P, 3) -> (n, P) (thesis); or ``flatten``: (n, 3P)."""

    def __init__(self, coord_scale: float = 1.0 / 25.0, mode: str = "point", mask_padding: bool = False) -> None:
        super().__init__()
        self.mask_padding = bool(mask_padding)
        if mode not in ("point", "flatten"):
            raise ValueError("reduction must be point or flatten, got %r" % (mode,))
        self.mode = mode
        self.fc = nn.Linear(3, 1) if mode == "point" else None
        self.register_buffer("scale", torch.tensor([coord_scale, coord_scale, 1.0], dtype=torch.float32))

    def out_features(self, n_points: int) -> int:
        return n_points if self.mode == "point" else 3 * n_points

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x * self.scale
        if self.mask_padding:  # padding rows -> (0, 0, 0): x, y times the validity flag
            x = torch.cat([x[..., :2] * x[..., 2:3], x[..., 2:3]], dim=-1)
        if self.fc is None:
            return x.flatten(1)
        return self.fc(x).squeeze(-1)


class DQNNet(nn.Module):
    """Fig 5.36: reduction, 3 x (FC + BatchNorm1d + ReLU), FC -> ``n_actions`` Q-values."""

    def __init__(self, n_points: int = STATE_SHAPE[0], hidden: Sequence[int] = (256, 128, 64),
                 n_actions: int = 4, coord_scale: float = 1.0 / 25.0, reduction: str = "point") -> None:
        super().__init__()
        self.reduce = PointReduction(coord_scale, reduction)
        layers = []
        width = self.reduce.out_features(n_points)
        for h in hidden:
            layers += [nn.Linear(width, int(h)), nn.BatchNorm1d(int(h)), nn.ReLU()]
            width = int(h)
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(width, n_actions)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.body(self.reduce(x)))


class PolicyNet(nn.Module):
    """Fig 5.32: reduction, 3 x (FC + LeakyReLU), FC -> ``n_outputs`` (goal pose, 7)."""

    def __init__(self, n_points: int = STATE_SHAPE[0], hidden: Sequence[int] = (256, 128, 64),
                 n_outputs: int = 7, coord_scale: float = 1.0 / 25.0, negative_slope: float = 0.01,
                 reduction: str = "point", mask_padding: bool = True) -> None:
        super().__init__()
        self.reduce = PointReduction(coord_scale, reduction, mask_padding)
        layers = []
        width = self.reduce.out_features(n_points)
        for h in hidden:
            layers += [nn.Linear(width, int(h)), nn.LeakyReLU(negative_slope)]
            width = int(h)
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(width, n_outputs)
        # output de-normalisation (train-set mean / std of the targets; 0 / 1 = raw outputs)
        self.register_buffer("out_mean", torch.zeros(n_outputs))
        self.register_buffer("out_std", torch.ones(n_outputs))

    def forward_normalized(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.body(self.reduce(x)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_normalized(x) * self.out_std + self.out_mean
