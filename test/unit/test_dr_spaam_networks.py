"""DROW3 / DR-SPAAM architecture: shapes per width, spatial-attention memory, loss, smoke training."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from social_active_perception.perception.dr_spaam.cutouts import sanitize_ranges, scan_angles, scan_cutouts
from social_active_perception.perception.dr_spaam.detector import fuse_batchnorm
from social_active_perception.perception.dr_spaam.networks import (
    DROW3,
    DRSPAAM,
    NetworkConfig,
    SpatialAttentionMemory,
    build_network,
    detection_loss,
    memory_length,
    run_network,
)
from social_active_perception.perception.dr_spaam.targets import point_targets

torch.set_num_threads(1)


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


@pytest.mark.parametrize("width,chans", [(1.0, (64, 128, 256, 512, 128)), (0.5, (32, 64, 128, 256, 64)),
                                         (0.25, (16, 32, 64, 128, 32))])
def test_channel_widths(width, chans):
    c = NetworkConfig(width=width).channels()
    assert (c["c64"], c["c128"], c["c256"], c["c512"], c["emb"]) == chans


def test_published_backbone_layout():
    net = DROW3()
    convs = [m for m in net.modules() if isinstance(m, torch.nn.Conv1d)]
    # 11 conv3 layers + 2 heads
    assert [(m.in_channels, m.out_channels, m.kernel_size[0]) for m in convs] == [
        (1, 64, 3), (64, 64, 3), (64, 128, 3), (128, 128, 3), (128, 128, 3), (128, 256, 3),
        (256, 256, 3), (256, 256, 3), (256, 512, 3), (512, 256, 3), (256, 128, 3), (128, 1, 1), (128, 2, 1)]
    lrelu = [m for m in net.modules() if isinstance(m, torch.nn.LeakyReLU)]
    assert len(lrelu) == 11 and all(m.negative_slope == 0.1 for m in lrelu)
    assert sum(isinstance(m, torch.nn.BatchNorm1d) for m in net.modules()) == 11
    assert net.backbone.dropout == 0.5
    spaam = DRSPAAM()
    emb = spaam.memory.embed[0]
    assert (emb.in_channels, emb.out_channels, emb.kernel_size[0]) == (256, 128, memory_length(56)) == (256, 128, 14)
    assert spaam.memory.alpha == 0.5 and spaam.memory.window_size == 11


@pytest.mark.parametrize("model", ["drow3", "dr_spaam"])
@pytest.mark.parametrize("width", [1.0, 0.5, 0.25])
def test_output_shapes_every_width(model, width):
    net = build_network({"model": model, "width": width}).eval()
    x = torch.randn(2, 40, 3, 56, generator=_gen(0))
    with torch.no_grad():
        logit, reg = run_network(net, x)
    assert logit.shape == (2, 40)
    assert reg.shape == (2, 40, 2)
    assert torch.isfinite(logit).all() and torch.isfinite(reg).all()


def dense_reference(mem, x_new, embed, alpha, window, panoramic):
    """Published formulation: dense (cutout x cutout) similarity, masked softmax, matmul."""
    b, ct, c, length = x_new.shape
    emb_x = embed(x_new.reshape(b * ct, c, length)).reshape(b, ct, -1)
    emb_m = embed(mem.reshape(b * ct, c, length)).reshape(b, ct, -1)
    sim = emb_x @ emb_m.transpose(1, 2)
    hw = window // 2
    cols = torch.arange(ct)[:, None] + torch.arange(-hw, window - hw)[None, :]
    cols = cols % ct if panoramic else cols.clamp(0, ct - 1)
    mask = torch.zeros(ct, ct)
    mask[torch.arange(ct)[:, None].expand_as(cols), cols] = 1.0
    sim = sim - 1e10 * (1.0 - mask)
    ex = torch.exp(sim - sim.max(dim=-1, keepdim=True)[0]) * mask
    w = ex / ex.sum(dim=-1, keepdim=True)
    att = (w @ mem.reshape(b, ct, -1)).reshape(b, ct, c, length)
    return alpha * x_new + (1 - alpha) * att


@pytest.mark.parametrize("panoramic", [False, True])
@pytest.mark.parametrize("window,ct", [(11, 30), (17, 40), (11, 6)])
def test_memory_matches_dense_published_formulation(panoramic, window, ct):
    torch.manual_seed(0)
    m = SpatialAttentionMemory(channels=8, length=14, embedding=6, alpha=0.5, window_size=window, panoramic=panoramic)
    m.eval()
    x1 = torch.randn(2, ct, 8, 14, generator=_gen(1))
    x2 = torch.randn(2, ct, 8, 14, generator=_gen(2))
    with torch.no_grad():
        out1, w1 = m(x1)
        assert w1 is None and torch.equal(out1, x1)  # first scan: memory = features
        out2, w2 = m(x2)
        ref = dense_reference(x1, x2, m.embed, 0.5, window, panoramic)
    assert w2.shape == (2, ct, window)
    assert torch.allclose(w2.sum(-1), torch.ones(2, ct), atol=1e-6)
    assert torch.allclose(out2, ref, atol=1e-5)


def test_memory_update_is_alpha_blend():
    m = SpatialAttentionMemory(channels=4, length=14, embedding=3, alpha=0.5, window_size=1, panoramic=False).eval()
    x1 = torch.randn(1, 9, 4, 14, generator=_gen(3))
    x2 = torch.randn(1, 9, 4, 14, generator=_gen(4))
    x3 = torch.randn(1, 9, 4, 14, generator=_gen(5))
    with torch.no_grad():
        m(x1)
        out2, _ = m(x2)
        out3, _ = m(x3)
    # window 1: attention is the cutout itself -> M2 = a x2 + (1 - a) x1, M3 = a x3 + (1 - a) M2
    assert torch.allclose(out2, 0.5 * x2 + 0.5 * x1, atol=1e-6)
    assert torch.allclose(out3, 0.5 * x3 + 0.25 * x2 + 0.25 * x1, atol=1e-6)
    # identical cutouts: any attention averages equal memories -> the same blend with window 11
    m11 = SpatialAttentionMemory(channels=4, length=14, embedding=3, alpha=0.3, window_size=11, panoramic=False).eval()
    a = torch.randn(1, 1, 4, 14, generator=_gen(6)).expand(1, 9, 4, 14).contiguous()
    b = torch.randn(1, 1, 4, 14, generator=_gen(7)).expand(1, 9, 4, 14).contiguous()
    with torch.no_grad():
        m11(a)
        out, _ = m11(b)
    assert torch.allclose(out, 0.3 * b + 0.7 * a, atol=1e-6)


def test_memory_reset_and_shape_change():
    m = SpatialAttentionMemory(channels=4, length=14, embedding=3, alpha=0.5, window_size=3, panoramic=False).eval()
    x = torch.randn(1, 9, 4, 14, generator=_gen(8))
    with torch.no_grad():
        m(x)
        assert m.memory is not None
        m.reset()
        assert m.memory is None
        m(x)
        y = torch.randn(1, 12, 4, 14, generator=_gen(9))
        out, w = m(y)  # other cutout count: restart from the new features
    assert w is None and torch.equal(out, y)


def test_dr_spaam_sequence_equals_sequential_inference():
    net = DRSPAAM(width=0.25).eval()
    x = torch.randn(1, 25, 4, 56, generator=_gen(10))
    with torch.no_grad():
        logit_seq, reg_seq, _ = net(x)  # resets, then feeds the 4 scans
        net.reset()
        for t in range(4):
            logit, reg, _ = net(x[:, :, t : t + 1], inference=True)
    assert torch.allclose(logit, logit_seq, atol=1e-5)
    assert torch.allclose(reg, reg_seq, atol=1e-5)
    # without inference=True every call restarts: one scan alone
    with torch.no_grad():
        alone, _, _ = net(x[:, :, 3:4])
        net.reset()
        first, _, _ = net(x[:, :, 3:4], inference=True)
    assert torch.allclose(alone, first, atol=1e-6)
    assert not torch.allclose(alone, logit, atol=1e-4)


def test_drow3_sums_scans_after_block2():
    net = DROW3(width=0.25).eval()
    x = torch.randn(1, 10, 2, 56, generator=_gen(11))
    with torch.no_grad():
        logit, _ = net(x)
        f = net.backbone.early(x[0, :, 0:1]) + net.backbone.early(x[0, :, 1:2])
        ref, _ = net.backbone.late(f)
    assert torch.allclose(logit[0], ref, atol=1e-5)


def test_fused_batchnorm_same_outputs():
    net = DRSPAAM(width=0.5)
    # non-trivial BN statistics
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            g = _gen(m.num_features)
            m.running_mean.copy_(torch.randn(m.num_features, generator=g) * 0.1)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.num_features, generator=g) + 0.5)
    net.eval()
    fused = fuse_batchnorm(net)
    x = torch.randn(1, 30, 2, 56, generator=_gen(12))
    with torch.no_grad():
        a = net(x)
        b = fused(x)
    assert not any(isinstance(m, torch.nn.BatchNorm1d) for m in fused.modules())
    assert torch.allclose(a[0], b[0], atol=1e-4) and torch.allclose(a[1], b[1], atol=1e-4)


def test_loss_published_terms():
    logits = torch.tensor([[0.0, 0.0, 2.0, 0.0]])
    offsets = torch.tensor([[[0.0, 0.0], [3.0, 4.0], [0.0, 0.0], [1.0, 1.0]]])
    tcls = torch.tensor([[1, 0, -1, -2]])
    treg = torch.zeros(1, 4, 2)
    loss, parts = detection_loss(logits, offsets, tcls, treg)
    # BCE over targets {1, 0} at logit 0 = ln 2; offsets on cls 1 and -1: |(0,0)| and |(0,0)| = 0
    assert parts["cls"] == pytest.approx(np.log(2.0), abs=1e-6)
    assert parts["reg"] == pytest.approx(0.0, abs=1e-5)
    tcls2 = torch.tensor([[1, 1, 0, 0]])
    _, parts2 = detection_loss(logits, offsets, tcls2, treg)
    assert parts2["reg"] == pytest.approx(2.5, abs=1e-5)  # mean(|0|, |(3,4)|) = 2.5
    assert float(loss) == pytest.approx(parts["cls"] + parts["reg"], abs=1e-6)


def _synthetic_scan(rng: np.random.Generator):
    angles = scan_angles(-1.8044, 0.005774, 626)
    n = 1 + rng.integers(3)
    people = np.stack([rng.uniform(1.0, 4.0, n), rng.uniform(-2.0, 2.0, n)], axis=1)
    r = np.full(626, 6.0) / np.maximum(np.abs(np.cos(angles)), 0.3)
    pts_dir = np.stack([np.cos(angles), np.sin(angles)], 1)
    for p in people:
        for leg in (p + [0.0, 0.1], p - [0.0, 0.1]):  # two legs, radius 0.06, ray-cast
            b = pts_dir @ leg
            disc = b * b - (leg @ leg - 0.06 ** 2)
            hit = (disc > 0) & (b > 0)
            t = b - np.sqrt(np.where(hit, disc, 0.0))
            r = np.where(hit & (t < r), t, r)
    return sanitize_ranges(r), angles, people


def test_smoke_training_reduces_loss():
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    net = build_network({"model": "dr_spaam", "width": 0.25, "dropout": 0.0})
    scans = [_synthetic_scan(rng) for _ in range(2)]
    xs, tc, tr = [], [], []
    for r, a, people in scans:
        xs.append(scan_cutouts(r, a, stride=2)[:, None, :])
        c, g, _ = point_targets(r, a, people, stride=2)
        tc.append(c)
        tr.append(g)
    assert all((c == 1).sum() > 0 for c in tc)
    x = torch.from_numpy(np.stack(xs))
    target_cls = torch.from_numpy(np.stack(tc))
    target_reg = torch.from_numpy(np.stack(tr))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    net.train()
    losses = []
    for _ in range(15):
        logit, reg, _ = net(x)
        loss, _ = detection_loss(logit, reg, target_cls, target_reg)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert np.isfinite(losses).all()
    assert losses[-1] < 0.7 * losses[0]
