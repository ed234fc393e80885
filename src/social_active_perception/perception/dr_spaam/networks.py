"""DROW3 and DR-SPAAM networks (torch), after Jia, Hermans, Leibe, IROS 2020.

Both networks classify every cutout (one per centre beam, see :mod:`.cutouts`) as person / not
person and regress an offset from the centre point to the person's centre (a *vote*).

Backbone (published layout, channel counts at ``width = 1``)::

    block 1: conv3(1->64)   conv3(64->64)   conv3(64->128)   max-pool 2, dropout 0.5   (56 -> 28)
    block 2: conv3(128->128) conv3(128->128) conv3(128->256) max-pool 2, dropout 0.5   (28 -> 14)
      -- DROW3: features of the T input scans are summed here
      -- DR-SPAAM: features go through the spatial-attention memory here
    block 3: conv3(256->256) conv3(256->256) conv3(256->512) max-pool 2, dropout 0.5   (14 -> 7)
    block 4: conv3(512->256) conv3(256->128), global average pool
    heads:   conv1(128->1) classification logit, conv1(128->2) offset (dx, dy)

where ``conv3`` = Conv1d(k=3, pad=1) + BatchNorm1d + LeakyReLU(0.1). ``width`` multiplies every
channel count (and the memory's embedding length) for speed: 1.0 is the published network.

Spatial-attention memory (DR-SPAAM): with memory ``M`` (the block-2 features of the past, one per
cutout) and new features ``X`` of the current scan, an embedding ``e(.)`` (Conv1d over the whole
feature length + BN + LeakyReLU) gives similarities ``s_ij = e(X_i) . e(M_j)`` for cutouts ``j``
in a window of ``window_size`` cutouts around ``i``; ``w_ij = softmax_j(s_ij)`` and the memory is
updated auto-regressively::

    M_i <- alpha * X_i + (1 - alpha) * sum_j w_ij M_j           (alpha = 0.5 published)

On the first scan ``M <- X``. The attended sum runs over window offsets (a loop of ``window_size``
vectorised steps), not over a dense cutout x cutout matrix: same numbers as the published masked
dense softmax, but O(cutouts x window) instead of O(cutouts^2).

Offsets follow the published *canonical frame* of each centre point: ``dy`` along the beam (away
from the sensor), ``dx`` perpendicular to it, towards increasing angle; see
:func:`.postprocess.votes_to_xy`.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Dict, Optional, Tuple

import torch
import torch.nn.functional as F
from torch import nn

MODEL_NAMES = ("drow3", "dr_spaam")


@dataclass(frozen=True)
class NetworkConfig:
    """Architecture hyper-parameters (primitive types only: stored in checkpoints)."""

    model: str = "dr_spaam"
    """``"drow3"`` (no memory) or ``"dr_spaam"`` (spatial-attention memory)."""
    width: float = 1.0
    """Channel multiplier: 1.0 published, 0.5 / 0.25 for speed."""
    dropout: float = 0.5
    num_points: int = 56
    """Cutout length P (must match the cutout config)."""
    alpha: float = 0.5
    """Auto-regressive update rate of the memory (DR-SPAAM)."""
    window_size: int = 11
    """Neighbourhood (in cutouts) of the spatial attention: 11 (DROW data) or 17 published."""
    embedding_length: int = 128
    """Embedding length of the attention at width 1 (scaled by ``width``)."""
    panoramic: bool = False
    """Wrap the attention window around the scan ends (360 deg scanners)."""

    def __post_init__(self) -> None:
        if self.model not in MODEL_NAMES:
            raise ValueError("model must be one of %s, got %r" % (MODEL_NAMES, self.model))
        if not self.width > 0:
            raise ValueError("width must be > 0")
        if self.num_points < 8:
            raise ValueError("num_points must be >= 8 (three poolings by 2)")
        if self.window_size < 1:
            raise ValueError("window_size must be >= 1")
        if not 0.0 <= self.alpha <= 1.0:
            raise ValueError("alpha must be in [0, 1]")

    def to_dict(self) -> Dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Optional[Dict[str, Any]]) -> NetworkConfig:
        data = dict(data or {})
        return cls(**{k: data[k] for k in cls.__dataclass_fields__ if k in data})

    def channels(self) -> Dict[str, int]:
        """Scaled channel counts ``c64 .. c512`` and ``emb``."""
        def sc(c: int) -> int:
            return max(1, int(round(c * self.width)))

        return {"c64": sc(64), "c128": sc(128), "c256": sc(256), "c512": sc(512), "emb": sc(self.embedding_length)}


def conv_block(c_in: int, c_out: int) -> nn.Sequential:
    """Conv1d(k=3, pad=1) + BatchNorm1d + LeakyReLU(0.1)."""
    return nn.Sequential(
        nn.Conv1d(c_in, c_out, kernel_size=3, padding=1),
        nn.BatchNorm1d(c_out),
        nn.LeakyReLU(negative_slope=0.1, inplace=True),
    )


def _init_weights(module: nn.Module) -> None:
    """Published initialisation: Kaiming-normal convs (leaky ReLU, a=0.1), BN weight 1, bias 0."""
    for m in module.modules():
        if isinstance(m, nn.Conv1d):
            nn.init.kaiming_normal_(m.weight, a=0.1, nonlinearity="leaky_relu")
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.BatchNorm1d):
            nn.init.constant_(m.weight, 1.0)
            nn.init.constant_(m.bias, 0.0)


def memory_length(num_points: int) -> int:
    """Feature length after two poolings by 2 (floor, as ``max_pool1d``)."""
    return (num_points // 2) // 2


class _Backbone(nn.Module):
    """Blocks 1-4 and the two heads, shared by DROW3 and DR-SPAAM."""

    def __init__(self, cfg: NetworkConfig):
        super().__init__()
        c = cfg.channels()
        self.dropout = float(cfg.dropout)
        self.block1 = nn.Sequential(conv_block(1, c["c64"]), conv_block(c["c64"], c["c64"]), conv_block(c["c64"], c["c128"]))
        self.block2 = nn.Sequential(
            conv_block(c["c128"], c["c128"]), conv_block(c["c128"], c["c128"]), conv_block(c["c128"], c["c256"])
        )
        self.block3 = nn.Sequential(
            conv_block(c["c256"], c["c256"]), conv_block(c["c256"], c["c256"]), conv_block(c["c256"], c["c512"])
        )
        self.block4 = nn.Sequential(conv_block(c["c512"], c["c256"]), conv_block(c["c256"], c["c128"]))
        self.head_cls = nn.Conv1d(c["c128"], 1, kernel_size=1)
        self.head_reg = nn.Conv1d(c["c128"], 2, kernel_size=1)
        self.feature_channels = c["c256"]

    def _pool(self, x: torch.Tensor) -> torch.Tensor:
        x = F.max_pool1d(x, kernel_size=2)
        if self.dropout > 0:
            x = F.dropout(x, p=self.dropout, training=self.training)
        return x

    def early(self, x: torch.Tensor) -> torch.Tensor:
        """(K, 1, P) cutouts -> (K, C256, P // 4) features (blocks 1-2)."""
        return self._pool(self.block2(self._pool(self.block1(x))))

    def late(self, x: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        """(K, C256, L) features -> logits (K,), offsets (K, 2) (blocks 3-4 + heads)."""
        x = self._pool(self.block3(x))
        x = self.block4(x)
        x = torch.mean(x, dim=-1, keepdim=True)  # global average pool
        return self.head_cls(x).reshape(-1), self.head_reg(x).reshape(-1, 2)


def _check_input(x: torch.Tensor) -> Tuple[int, int, int, int]:
    if x.dim() != 4:
        raise ValueError("input must be (batch, cutouts, scans, points), got shape %s" % (tuple(x.shape),))
    b, ct, t, p = x.shape
    return int(b), int(ct), int(t), int(p)


class DROW3(nn.Module):
    """DROW3: the backbone without memory; ``T > 1`` scans are fused by summing block-2 features.

    ``forward(x)`` with ``x`` of shape (batch, cutouts, scans T, points P) returns classification
    logits (batch, cutouts) and offsets (batch, cutouts, 2).
    """

    def __init__(self, cfg: Optional[NetworkConfig] = None, **kwargs: Any):
        super().__init__()
        base = cfg or NetworkConfig(model="drow3")
        self.cfg = NetworkConfig.from_dict({**base.to_dict(), **kwargs, "model": "drow3"})
        self.backbone = _Backbone(self.cfg)
        _init_weights(self)

    def forward(self, x: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        b, ct, t, p = _check_input(x)
        feat = self.backbone.early(x.reshape(b * ct * t, 1, p))
        feat = feat.reshape(b * ct, t, feat.shape[-2], feat.shape[-1]).sum(dim=1)
        logit, reg = self.backbone.late(feat)
        return logit.reshape(b, ct), reg.reshape(b, ct, 2)


class SpatialAttentionMemory(nn.Module):
    """Similarity-based spatial attention + auto-regressive memory update (see module docstring).

    State: ``memory`` (batch, cutouts, C, L) or None. ``forward(x_new)`` returns the updated memory
    and the attention weights (batch, cutouts, window) with :attr:`last_neighbours` the matching
    (cutouts, window) neighbour indices (invalid ones masked with weight 0); on the first call (or
    after :meth:`reset`, or when the cutout count / batch changes) the memory is ``x_new`` and the
    weights are None.
    """

    def __init__(self, channels: int, length: int, embedding: int, alpha: float, window_size: int, panoramic: bool):
        super().__init__()
        self.alpha = float(alpha)
        self.window_size = int(window_size)
        self.panoramic = bool(panoramic)
        self.embed = nn.Sequential(
            nn.Conv1d(channels, embedding, kernel_size=length),
            nn.BatchNorm1d(embedding),
            nn.LeakyReLU(negative_slope=0.1, inplace=True),
        )
        self.memory: Optional[torch.Tensor] = None
        self.last_neighbours: Optional[torch.Tensor] = None
        self._nbr_cache: Dict[Tuple[int, str], Tuple[torch.Tensor, torch.Tensor]] = {}

    def reset(self) -> None:
        self.memory = None

    def neighbours(self, n_cutout: int, device: torch.device) -> Tuple[torch.Tensor, torch.Tensor]:
        """(cutouts, W) neighbour indices and validity mask of the attention window.

        Offsets ``-W//2 .. W - 1 - W//2``; non-panoramic windows are cut at the scan ends (as the
        published clamped mask, which counts an end cutout once), panoramic ones wrap, counting
        every cutout at most once when the scan has fewer cutouts than the window. For the
        published odd sizes (11, 17) this is the published window ``-W//2 .. +W//2``; an even ``W``
        has ``W`` entries here (the published code would use ``W + 1``).
        """
        key = (int(n_cutout), str(device))
        if key not in self._nbr_cache:
            hw = self.window_size // 2
            offs = torch.arange(-hw, self.window_size - hw, dtype=torch.long)
            raw = torch.arange(n_cutout, dtype=torch.long)[:, None] + offs[None, :]
            if self.panoramic:
                valid = (offs < -hw + n_cutout)[None, :].expand_as(raw).clone()
                idx = torch.remainder(raw, n_cutout)
            else:
                valid = (raw >= 0) & (raw < n_cutout)
                idx = raw.clamp(0, n_cutout - 1)
            self._nbr_cache[key] = (idx.to(device), valid.to(device))
        return self._nbr_cache[key]

    def _embed(self, flat: torch.Tensor) -> torch.Tensor:
        """``self.embed`` on (K, C * L) rows: the full-length Conv1d is computed as the equal
        ``F.linear`` (much faster on CPU than a convolution with output length 1)."""
        conv = self.embed[0]
        y = F.linear(flat, conv.weight.reshape(conv.weight.shape[0], -1), conv.bias).unsqueeze(-1)
        for m in list(self.embed)[1:]:
            y = m(y)
        return y.reshape(flat.shape[0], -1)

    def _padded_index(self, n_cutout: int, device: torch.device) -> torch.Tensor:
        """Cutout index of padded row ``k`` = neighbour ``k - W//2`` (wrapped or clamped)."""
        key = (int(n_cutout), "pad" + str(device))
        if key not in self._nbr_cache:
            hw = self.window_size // 2
            raw = torch.arange(-hw, n_cutout + self.window_size - 1 - hw, dtype=torch.long)
            pad = torch.remainder(raw, n_cutout) if self.panoramic else raw.clamp(0, n_cutout - 1)
            self._nbr_cache[key] = (pad.to(device), pad.to(device))
        return self._nbr_cache[key][0]

    def forward(self, x_new: torch.Tensor) -> Tuple[torch.Tensor, Optional[torch.Tensor]]:
        if self.memory is None or self.memory.shape != x_new.shape:
            self.memory = x_new
            self.last_neighbours = None
            return self.memory, None
        b, ct, c, length = x_new.shape
        mem = self.memory
        emb_x = self._embed(x_new.reshape(b * ct, c * length)).reshape(b, ct, -1)
        emb_m = self._embed(mem.reshape(b * ct, c * length)).reshape(b, ct, -1)
        idx, valid = self.neighbours(ct, x_new.device)
        # Padded copies along the cutout axis: row i + w of a padded copy is neighbour idx[i, w],
        # so every window offset is a contiguous slice (no per-offset gather).
        pad = self._padded_index(ct, x_new.device)
        emb_p = emb_m[:, pad]
        mem_p = mem[:, pad]
        n_w = idx.shape[1]
        sim = torch.stack([(emb_x * emb_p[:, w : w + ct]).sum(dim=-1) for w in range(n_w)], dim=-1)
        sim = sim.masked_fill(~valid[None], float("-inf"))
        weights = torch.softmax(sim, dim=-1)  # (B, CT, W)
        attended = mem_p[:, 0:ct] * weights[:, :, 0, None, None]
        for w in range(1, n_w):  # loop over window offsets (<= 17), vectorised over cutouts
            attended = attended.addcmul(mem_p[:, w : w + ct], weights[:, :, w, None, None])
        self.memory = self.alpha * x_new + (1.0 - self.alpha) * attended
        self.last_neighbours = idx
        return self.memory, weights


class DRSPAAM(nn.Module):
    """DR-SPAAM: backbone + :class:`SpatialAttentionMemory` between blocks 2 and 3.

    ``forward(x, inference=False)`` with ``x`` (batch, cutouts, T, P), scans oldest first: the
    memory is reset (unless ``inference``) and the T scans are fed one by one; detection runs on
    the final memory. Returns logits (batch, cutouts), offsets (batch, cutouts, 2) and the last
    attention weights (or None). With ``inference=True`` and T = 1 the memory persists across
    calls (deployment); :meth:`reset` clears it.
    """

    def __init__(self, cfg: Optional[NetworkConfig] = None, **kwargs: Any):
        super().__init__()
        base = cfg or NetworkConfig(model="dr_spaam")
        self.cfg = NetworkConfig.from_dict({**base.to_dict(), **kwargs, "model": "dr_spaam"})
        self.backbone = _Backbone(self.cfg)
        c = self.cfg.channels()
        self.memory = SpatialAttentionMemory(
            channels=c["c256"],
            length=memory_length(self.cfg.num_points),
            embedding=c["emb"],
            alpha=self.cfg.alpha,
            window_size=self.cfg.window_size,
            panoramic=self.cfg.panoramic,
        )
        _init_weights(self)

    def reset(self) -> None:
        self.memory.reset()

    def forward(
        self, x: torch.Tensor, inference: bool = False
    ) -> Tuple[torch.Tensor, torch.Tensor, Optional[torch.Tensor]]:
        b, ct, t, p = _check_input(x)
        if not inference:
            self.memory.reset()
        weights = None
        mem = None
        for i in range(t):  # loop over time steps
            feat = self.backbone.early(x[:, :, i, :].reshape(b * ct, 1, p))
            mem, weights = self.memory(feat.reshape(b, ct, feat.shape[-2], feat.shape[-1]))
        assert mem is not None
        logit, reg = self.backbone.late(mem.reshape(b * ct, mem.shape[-2], mem.shape[-1]))
        return logit.reshape(b, ct), reg.reshape(b, ct, 2), weights


def build_network(cfg: Any) -> nn.Module:
    """Network from a :class:`NetworkConfig` or a dict of its fields."""
    if not isinstance(cfg, NetworkConfig):
        cfg = NetworkConfig.from_dict(cfg)
    return DROW3(cfg) if cfg.model == "drow3" else DRSPAAM(cfg)


def run_network(net: nn.Module, x: torch.Tensor, inference: bool = False) -> Tuple[torch.Tensor, torch.Tensor]:
    """Forward either network; returns (logits (B, CT), offsets (B, CT, 2))."""
    if isinstance(net, DRSPAAM):
        logit, reg, _ = net(x, inference=inference)
    else:
        logit, reg = net(x)
    return logit, reg


def count_parameters(net: nn.Module) -> int:
    return int(sum(p.numel() for p in net.parameters()))


def detection_loss(
    logits: torch.Tensor, offsets: torch.Tensor, target_cls: torch.Tensor, target_reg: torch.Tensor
) -> Tuple[torch.Tensor, Dict[str, float]]:
    """Published training loss: BCE on points with target 0/1 + mean Euclidean offset error.

    ``target_cls``: 1 person, 0 background, -1 ignored for classification (but its offset is
    still supervised, like the published 'far neighbour' points), any value < -1 ignored
    entirely. Offsets are supervised where ``target_cls == 1`` or ``== -1``.
    Returns (loss, {"cls": .., "reg": ..}).
    """
    logits = logits.reshape(-1)
    tc = target_cls.reshape(-1).to(logits.dtype)
    valid = tc >= 0
    zero = logits.sum() * 0.0
    cls = F.binary_cross_entropy_with_logits(logits[valid], tc[valid]) if bool(valid.any()) else zero
    fg = (tc == 1) | (tc == -1)
    if bool(fg.any()):
        d = offsets.reshape(-1, 2)[fg] - target_reg.reshape(-1, 2).to(offsets.dtype)[fg]
        reg = torch.sqrt(torch.sum(d * d, dim=1) + 1e-12).mean()
    else:
        reg = zero
    total = cls + reg
    return total, {"cls": float(cls.detach()), "reg": float(reg.detach())}


def flops_per_cutout(cfg: NetworkConfig) -> int:
    """Multiply-accumulates of the conv stack per cutout (no memory), for the speed tables."""
    c = cfg.channels()
    p = cfg.num_points
    layers = [
        (p, 1, c["c64"]), (p, c["c64"], c["c64"]), (p, c["c64"], c["c128"]),
        (p // 2, c["c128"], c["c128"]), (p // 2, c["c128"], c["c128"]), (p // 2, c["c128"], c["c256"]),
        (p // 4, c["c256"], c["c256"]), (p // 4, c["c256"], c["c256"]), (p // 4, c["c256"], c["c512"]),
        (p // 8, c["c512"], c["c256"]), (p // 8, c["c256"], c["c128"]),
    ]
    return int(sum(length * ci * co * 3 for length, ci, co in layers) + 3 * c["c128"])


__all__ = [
    "DRSPAAM",
    "DROW3",
    "MODEL_NAMES",
    "NetworkConfig",
    "SpatialAttentionMemory",
    "build_network",
    "conv_block",
    "count_parameters",
    "detection_loss",
    "flops_per_cutout",
    "memory_length",
    "run_network",
]
