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

Option beside Fig 5.36 for the DQN: ``reduction="sector"`` (:class:`SectorReduction`), a fixed,
parameter-free and permutation-invariant summary of a *robot-frame* state (``frame: robot``):
the plane around ``base_footprint`` is cut into ``sectors`` equal angular sectors (one centred
on the heading); per sector the nearest UNDEFINED point, the nearest person and the number of
people (distances clipped to ``sector_range`` and divided by it; counts as ``log(1 + n)``), so
3 x ``sectors`` inputs. The Table 5.4 rows have no fixed meaning (a row is "the k-th nearest
point"), which the per-point reduction cannot undo; the sector summary gives the network "how
far is the wall straight ahead" directly.

Note: the per-point reduction maps each point to one scalar ``w1 x + w2 y + w3 f + b``, so the
network sees one projection of every point, not x and y separately - a limit of the thesis
architecture for regressing a goal position. Option beside it: ``reduction="flatten"`` feeds all
636 values to the first FC (``PolicyNet`` / ``DQNNet`` argument, checkpoint config).
"""
from __future__ import annotations

import math
from typing import Sequence

import torch
import torch.nn.functional as F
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


class SectorReduction(nn.Module):
    """(n, 2N, 3) robot-frame state -> (n, 3 K): per angular sector the nearest UNDEFINED point, the
    nearest person (distance / ``max_range``, clipped to 1 = nothing nearer) and ``log(1 + people)``.

    Rows ``0 .. N-1`` are detections, ``N .. 2N-1`` UNDEFINED points (Table 5.4); sector ``j``
    covers the angles ``[-pi + (j - 1/2) 2 pi / K, -pi + (j + 1/2) 2 pi / K)`` (``atan2(y, x)`` in
    ``base_footprint``), so sector ``K / 2`` is centred on the heading (for even ``K``).
    """

    def __init__(self, sectors: int = 16, max_range: float = 5.0) -> None:
        super().__init__()
        if sectors < 1 or not max_range > 0:
            raise ValueError("need sectors >= 1 and max_range > 0")
        self.sectors = int(sectors)
        self.max_range = float(max_range)

    def out_features(self, n_points: int) -> int:
        return 3 * self.sectors

    def sector_index(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        k = self.sectors
        a = torch.atan2(y, x) + math.pi + math.pi / k  # [0, 2 pi + pi / k)
        return torch.floor(a / (2.0 * math.pi) * k).long().remainder(k)

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        n_half = s.shape[1] // 2
        x, y = s[..., 0], s[..., 1]
        valid = s[..., 2] > 0.5
        member = F.one_hot(self.sector_index(x, y), self.sectors).bool() & valid.unsqueeze(-1)  # (n, P, K)
        d = torch.hypot(x, y).clamp(max=self.max_range).unsqueeze(-1).expand_as(member)
        far = torch.full_like(d, self.max_range)
        dk = torch.where(member, d, far)
        undefined = dk[:, n_half:].min(dim=1).values / self.max_range
        people = dk[:, :n_half].min(dim=1).values / self.max_range
        count = torch.log1p(member[:, :n_half].sum(dim=1).to(s.dtype))
        return torch.cat([undefined, people, count], dim=1)


class DQNNet(nn.Module):
    """Fig 5.36: reduction, 3 x (FC + BatchNorm1d + ReLU), FC -> ``n_actions`` Q-values."""

    def __init__(self, n_points: int = STATE_SHAPE[0], hidden: Sequence[int] = (256, 128, 64),
                 n_actions: int = 4, coord_scale: float = 1.0 / 25.0, reduction: str = "point",
                 mask_padding: bool = False, sectors: int = 16, sector_range: float = 5.0) -> None:
        super().__init__()
        if reduction == "sector":
            self.reduce: nn.Module = SectorReduction(sectors, sector_range)
        else:
            self.reduce = PointReduction(coord_scale, reduction, mask_padding)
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
