"""Pedestrians of the simulator: social force model (Helbing-Molnar / Moussaid, as in PedSim) and legs.

Frame: ``map`` for every position and velocity. All agents are integrated together (numpy arrays,
no Python loop over agents).

The model follows libpedsim (``Ped::Tagent``, thesis 3.1.4 and Eq 2.5-2.17) with the parameters of
``pedsim_simulator`` (its ``Config``):

* desired force ``(v0 e - v) / tau`` towards the current waypoint (Eq 2.6), ``tau = 0.5 s``;
  the desired speed ``v0 ~ N(1.34, 0.26) m/s`` per agent (clipped to ``[speed_min, speed_max]``) is
  also the speed cap (Eq 2.16-2.17 with ``v_max = v0``);
* social force of Moussaid-Helbing 2009 between agents (``lambda = 2``, ``gamma = 0.35``, ``n = 2``,
  ``n' = 3``, factor 5.1); the robot is one more (non-SFM) agent whose position difference is divided
  by 5 as libpedsim does, so people give it a wider berth (``robot_force = "pedsim"``, the default);
* or (``robot_force = "power_law"``) the robot repels walkers with the anticipatory time-to-collision
  force of Karamouzas, Skinner & Guy 2014 (PRL 113, 238701, "Universal power law governing
  pedestrian interactions"), which knows the robot's radius and velocity: the energy
  ``E(tau) = k tau^-2 exp(-tau / tau0)`` with ``k = 1.5 m^2/s^2`` (per unit mass) and ``tau0 = 3 s``
  (their fit to crowd data), ``tau`` the time until the person's disc (``robot_ttc_person_radius``)
  would touch the robot's footprint on the current relative velocity; force ``-grad_x E``
  (:func:`robot_power_law_force`), capped at ``robot_ttc_max_force`` (a numerical safeguard of ours
  for ``tau -> 0``; a person already within the radius sum and still closing in feels the cap
  straight away from the robot, the force's limit at the edge). Only people on a collision course
  feel it;
* obstacle force from the closest point of the closest wall/obstacle,
  ``exp(-(d - r_agent) / sigma)`` with ``r_agent = 0.35 m``, ``sigma = 0.2 m``, factor 10;
* group forces of Moussaid 2010 for walking groups: gaze (3.0), coherence (2.0), repulsion (1.0);
* a small random force (0.1, the "fluctuations" of Eq 2.15).

Integration is libpedsim's explicit Euler: ``v += dt a``, ``|v| <= v_max``, ``p += dt v``. As a
safety net beyond pedsim, a move that would cross a wall or box edge (or end inside a circular
obstacle) is cancelled and the velocity zeroed, so no agent ever passes through a wall.

Legs (the thesis' two-circle model; the ``realistic`` body model is :mod:`.bodies`): each person has
two legs (circles) ``leg_spacing`` apart across the heading; while walking they swing fore-aft in
antiphase, ``+-A sin(phase)`` with ``A = stride_amplitude * min(|v| / 1.34, 1.3)`` and a cadence of
``gait_frequency`` cycles per second.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from social_active_perception.sim.geometry.raycast import closest_xy, segments_intersect


@dataclass
class SocialForceParams:
    """Social force model parameters. Defaults = PedSim (libpedsim + pedsim_simulator Config)."""

    relaxation_time: float = 0.5
    agent_radius: float = 0.35
    force_desired: float = 1.0
    force_social: float = 5.1
    force_obstacle: float = 10.0
    sigma_obstacle: float = 0.2
    lambda_importance: float = 2.0
    gamma: float = 0.35
    n: float = 2.0
    n_prime: float = 3.0
    neighbor_range: float = 10.0
    robot_pos_diff_scaling: float = 5.0
    force_group_gaze: float = 3.0
    force_group_coherence: float = 2.0
    force_group_repulsion: float = 1.0
    group_vision_angle: float = np.pi / 2.0
    force_random: float = 0.1
    # robot as a time-to-collision source (robot_force = "power_law", Karamouzas et al. 2014)
    robot_ttc_k: float = 1.5
    robot_ttc_tau0: float = 3.0
    robot_ttc_person_radius: float = 0.25
    robot_ttc_max_force: float = 10.0
    speed_mean: float = 1.34
    speed_sigma: float = 0.26
    speed_min: float = 0.3
    speed_max: float = 2.0
    max_speed_factor: float = 1.0
    waypoint_radius: float = 0.4
    body_radius: float = 0.2
    # legs
    stride_amplitude: float = 0.25
    gait_frequency: float = 0.96
    leg_half_spacing: float = 0.10

    @classmethod
    def from_dict(cls, d: Optional[dict]) -> SocialForceParams:
        """Build from a config mapping; unknown keys raise ValueError."""
        d = dict(d or {})
        names = set(cls.__dataclass_fields__)
        bad = sorted(set(d) - names)
        if bad:
            raise ValueError("unknown social force parameter(s) %s (allowed: %s)" % (bad, sorted(names)))
        return cls(**{k: float(v) for k, v in d.items()})


PEDSIM = SocialForceParams()
"""Named preset: PedSim's values (thesis 3.1.4)."""

ROBOT_FORCES = ("pedsim", "power_law")
"""How walkers are repelled by the robot (see the module docstring)."""


def robot_power_law_force(pos: np.ndarray, vel: np.ndarray, robot_pos: np.ndarray, robot_vel: np.ndarray,
                          radius: float, params: SocialForceParams = PEDSIM) -> np.ndarray:
    """Karamouzas-Skinner-Guy 2014 time-to-collision force (M, 2) on agents (M, 2) from the robot.

    ``x = p - p_robot``, ``v = v_agent - v_robot``, ``R = radius`` (sum of the two radii): the time to
    collision ``tau`` solves ``|x + tau v| = R``, i.e. ``tau = (b - sqrt(d)) / a`` with ``a = |v|^2``,
    ``b = -x.v``, ``c = |x|^2 - R^2``, ``d = b^2 - a c``; ``E = k exp(-tau / tau0) / tau^2`` and
    ``F = -dE/dtau grad_x tau = k exp(-tau/tau0) / tau^2 (2/tau + 1/tau0) (-v + (b v + a x)/sqrt(d)) / a``.
    Zero when not on a collision course (``b <= 0`` or ``d <= 0``). Already within ``R`` of the robot
    (``c <= 0``) and still closing in (``b > 0``): the cap ``robot_ttc_max_force`` straight away from
    the robot, ``x / |x|`` - the limit of the force as ``c -> 0+`` (``tau -> 0``, ``sqrt(d) -> b``), so
    the force does not drop from the cap to zero as a person comes within ``R`` (e.g. turning round
    at a waypoint beside the robot or cutting across its front: issue 17's robot->person contacts).
    """
    x = np.asarray(pos, dtype=float).reshape(-1, 2) - np.asarray(robot_pos, dtype=float).reshape(1, 2)
    v = np.asarray(vel, dtype=float).reshape(-1, 2) - np.asarray(robot_vel, dtype=float).reshape(1, 2)
    a = (v * v).sum(axis=1)
    b = -(x * v).sum(axis=1)
    c = (x * x).sum(axis=1) - radius * radius
    d = b * b - a * c
    out = np.zeros_like(x)
    cap = params.robot_ttc_max_force
    inside = (b > 0.0) & (c <= 0.0)
    if inside.any():
        xn = np.hypot(x[inside, 0], x[inside, 1])
        out[inside] = cap * x[inside] / np.maximum(xn, 1e-9)[:, None]
    ok = (a > 1e-12) & (b > 0.0) & (c > 0.0) & (d > 0.0)
    if not ok.any():
        return out
    a, b, d, x, v = a[ok], b[ok], d[ok], x[ok], v[ok]
    sd = np.sqrt(d)
    tau = (b - sd) / a
    tau = np.maximum(tau, 1e-6)
    k, tau0 = params.robot_ttc_k, params.robot_ttc_tau0
    coef = k * np.exp(-tau / tau0) / (tau * tau) * (2.0 / tau + 1.0 / tau0) / a
    f = coef[:, None] * (-v + (b[:, None] * v + a[:, None] * x) / sd[:, None])
    mag = np.hypot(f[:, 0], f[:, 1])
    f *= np.minimum(1.0, cap / np.maximum(mag, 1e-12))[:, None]
    out[ok] = f
    return out


def draw_desired_speeds(rng: np.random.Generator, n: int, params: SocialForceParams = PEDSIM) -> np.ndarray:
    """Desired speeds ``v0 ~ N(speed_mean, speed_sigma)`` (m/s), clipped to ``[speed_min, speed_max]``."""
    v = rng.normal(params.speed_mean, params.speed_sigma, size=n)
    return np.clip(v, params.speed_min, params.speed_max)


def social_force_pairs(dx: np.ndarray, dy: np.ndarray, vdx: np.ndarray, vdy: np.ndarray,
                       params: SocialForceParams = PEDSIM):
    """Moussaid-Helbing 2009 social force for pairs, elementwise on 1-D arrays (before ``force_social``).

    Exactly libpedsim's ``Tagent::socialForce`` term by term: ``d = (dx, dy) = p_j - p_i`` (already
    divided by the robot scaling where it applies), ``(vdx, vdy) = v_i - v_j``,
    ``t = lambda (v_i - v_j) + d/|d|``, ``B = gamma |t|``, ``theta`` = signed angle from ``t`` to ``d``,
    ``f = -exp(-|d|/B - (n' B theta)^2) t/|t| - sign(theta) exp(-|d|/B - (n B theta)^2) n_left(t/|t|)``.
    Returns ``(fx, fy)`` on agent ``i``; pairs with ``|d| = 0`` or ``|t| = 0`` give 0.
    """
    dist = np.sqrt(dx * dx + dy * dy)
    inv_d = 1.0 / np.where(dist > 1e-9, dist, 1.0)
    ex, ey = dx * inv_d, dy * inv_d
    tx = params.lambda_importance * vdx + ex
    ty = params.lambda_importance * vdy + ey
    tlen = np.sqrt(tx * tx + ty * ty)
    ok = (dist > 1e-9) & (tlen > 1e-9)
    tlen = np.where(ok, tlen, 1.0)
    tx /= tlen
    ty /= tlen
    theta = np.arctan2(tx * ey - ty * ex, tx * ex + ty * ey)
    b = params.gamma * tlen
    base = -dist / b
    f_v = -np.exp(base - (params.n_prime * b * theta) ** 2)
    f_a = -np.sign(theta) * np.exp(base - (params.n * b * theta) ** 2)
    fx = np.where(ok, f_v * tx - f_a * ty, 0.0)  # left normal of (tx, ty) is (-ty, tx)
    fy = np.where(ok, f_v * ty + f_a * tx, 0.0)
    return fx, fy


def social_force(pos: np.ndarray, vel: np.ndarray, other_pos: np.ndarray, other_vel: np.ndarray,
                 params: SocialForceParams = PEDSIM, scale: Optional[np.ndarray] = None,
                 max_range: float = np.inf) -> np.ndarray:
    """Summed social force (M, 2) on agents (M, 2) from others (K, 2) within ``max_range``.

    ``scale[j]`` divides the position difference to ``j`` (libpedsim's robot scaling). Others at the
    same position as the agent (itself) contribute nothing. Only neighbour pairs are evaluated.
    """
    m = pos.shape[0]
    dx = other_pos[None, :, 0] - pos[:, None, 0]
    dy = other_pos[None, :, 1] - pos[:, None, 1]
    d2 = dx * dx + dy * dy
    mask = d2 > 1e-18
    if np.isfinite(max_range):
        mask &= d2 <= max_range * max_range
    ii, jj = np.nonzero(mask)
    out = np.zeros((m, 2))
    if ii.size == 0:
        return out
    pdx = dx[ii, jj]
    pdy = dy[ii, jj]
    if scale is not None:
        sc = scale[jj]
        pdx = pdx / sc
        pdy = pdy / sc
    vdx = vel[ii, 0] - other_vel[jj, 0]
    vdy = vel[ii, 1] - other_vel[jj, 1]
    fx, fy = social_force_pairs(pdx, pdy, vdx, vdy, params)
    out[:, 0] = np.bincount(ii, weights=fx, minlength=m)
    out[:, 1] = np.bincount(ii, weights=fy, minlength=m)
    return out


def obstacle_force(pos: np.ndarray, segments: np.ndarray, circles: np.ndarray,
                   params: SocialForceParams = PEDSIM) -> np.ndarray:
    """libpedsim's obstacle force (before its factor): from the closest point of the closest obstacle.

    ``exp(-(|p - c| - agent_radius) / sigma_obstacle) (p - c)/|p - c|``; (M, 2). No obstacle -> 0.
    """
    m = pos.shape[0]
    best_d = np.full(m, np.inf)
    best_diff = np.zeros((m, 2))
    if segments.shape[0]:
        cx, cy, dist = closest_xy(pos, segments)
        k = np.argmin(dist, axis=1)
        rows = np.arange(m)
        best_d = dist[rows, k]
        best_diff = pos - np.stack([cx[rows, k], cy[rows, k]], axis=1)
    if circles.shape[0]:
        dc = pos[:, None, :] - circles[None, :, :2]
        dcn = np.hypot(dc[..., 0], dc[..., 1])
        surf = dcn - circles[None, :, 2]
        k = np.argmin(surf, axis=1)
        rows = np.arange(m)
        closer = surf[rows, k] < best_d
        if closer.any():
            n = dcn[rows, k]
            unit = dc[rows, k] / np.where(n > 1e-9, n, 1.0)[:, None]
            diff_c = unit * surf[rows, k][:, None]
            best_diff = np.where(closer[:, None], diff_c, best_diff)
            best_d = np.where(closer, np.abs(surf[rows, k]), best_d)
    out = np.zeros((m, 2))
    ok = np.isfinite(best_d) & (best_d > 1e-9)
    amount = np.exp(-(best_d[ok] - params.agent_radius) / params.sigma_obstacle)
    out[ok] = amount[:, None] * best_diff[ok] / best_d[ok][:, None]
    return out


class Pedestrians:
    """State of all simulated people (``map`` frame) and the social force integration.

    Arrays (N = number of people): ``pos`` (N, 2), ``vel`` (N, 2), ``yaw`` (N,), ``speed0`` (N,) desired
    speed, ``moving`` (N,) bool (walking and not yet arrived), ``group`` (N,) int (-1 = none),
    ``waypoints`` (N, W, 2) padded, ``n_waypoints`` (N,), ``wp_index`` (N,), ``loop`` (N,) bool,
    ``leg_radii`` (N, 2), ``phase`` (N,) gait phase.
    """

    def __init__(self, pos: np.ndarray, yaw: np.ndarray, speed0: np.ndarray, walking: np.ndarray,
                 group: np.ndarray, waypoints: np.ndarray, n_waypoints: np.ndarray, loop: np.ndarray,
                 leg_radii: np.ndarray, params: SocialForceParams = PEDSIM, phase: Optional[np.ndarray] = None):
        n = pos.shape[0]
        self.params = params
        self.pos = np.asarray(pos, dtype=float).reshape(n, 2).copy()
        self.vel = np.zeros((n, 2))
        self.yaw = np.asarray(yaw, dtype=float).reshape(n).copy()
        self.speed0 = np.asarray(speed0, dtype=float).reshape(n).copy()
        self.walking = np.asarray(walking, dtype=bool).reshape(n).copy()
        self.moving = self.walking.copy()
        self.group = np.asarray(group, dtype=np.int64).reshape(n).copy()
        wps = np.asarray(waypoints, dtype=float)
        self.waypoints = wps.reshape(n, wps.shape[1] if wps.ndim == 3 else 0, 2).copy()
        self.n_waypoints = np.asarray(n_waypoints, dtype=np.int64).reshape(n).copy()
        self.loop = np.asarray(loop, dtype=bool).reshape(n).copy()
        self.wp_index = np.where(self.n_waypoints > 1, 1, 0).astype(np.int64)
        self.leg_radii = np.asarray(leg_radii, dtype=float).reshape(n, 2).copy()
        self.phase = np.zeros(n) if phase is None else np.asarray(phase, dtype=float).reshape(n).copy()
        self._legs: Optional[np.ndarray] = None

    @property
    def n(self) -> int:
        return self.pos.shape[0]

    def targets(self) -> np.ndarray:
        """Current waypoint (N, 2) of every agent (its own position when it has none)."""
        if self.waypoints.shape[1] == 0:
            return self.pos.copy()
        idx = np.clip(self.wp_index, 0, self.waypoints.shape[1] - 1)
        t = self.waypoints[np.arange(self.n), idx]
        return np.where((self.n_waypoints > 0)[:, None], t, self.pos)

    def _advance_waypoints(self) -> None:
        mv = self.moving & (self.n_waypoints > 0)
        if not mv.any():
            return
        d = np.hypot(*(self.targets() - self.pos).T)
        reached = mv & (d < self.params.waypoint_radius)
        if not reached.any():
            return
        nxt = self.wp_index + 1
        at_end = nxt >= self.n_waypoints
        wrap = reached & at_end & self.loop
        stop = reached & at_end & ~self.loop
        self.wp_index = np.where(reached & ~at_end, nxt, self.wp_index)
        self.wp_index = np.where(wrap, 0, self.wp_index)
        self.moving = self.moving & ~stop

    def forces(self, segments: np.ndarray, circles: np.ndarray, robot_pos: Optional[np.ndarray] = None,
               robot_vel: Optional[np.ndarray] = None, rng: Optional[np.random.Generator] = None,
               robot_radius: float = 0.275, robot_force: str = "pedsim") -> np.ndarray:
        """Total SFM acceleration (N, 2) of every agent (0 for agents that do not move).

        ``robot_pos`` / ``robot_vel`` (map) make the robot a source of repulsion, as ``robot_force``
        says (:data:`ROBOT_FORCES`); ``robot_radius`` is its footprint (``power_law`` only)."""
        if robot_force not in ROBOT_FORCES:
            raise ValueError("robot_force must be one of %s, got %r" % (ROBOT_FORCES, robot_force))
        p = self.params
        acc = np.zeros((self.n, 2))
        idx = np.nonzero(self.moving)[0]
        # agents that arrived (not looping) brake: desired force -v / tau
        braking = ~self.moving
        acc[braking] = -self.vel[braking] / p.relaxation_time
        if idx.size == 0:
            return acc
        pos = self.pos[idx]
        vel = self.vel[idx]
        # desired force (Eq 2.5-2.6)
        d = self.targets()[idx] - pos
        dn = np.hypot(d[:, 0], d[:, 1])
        e = d / np.where(dn > 1e-9, dn, 1.0)[:, None]
        f_des = (self.speed0[idx, None] * e - vel) / p.relaxation_time
        # social force with every other person (and the robot)
        opos, ovel = self.pos, self.vel
        scale = np.ones(self.n)
        rv = np.zeros((1, 2)) if robot_vel is None else np.asarray(robot_vel, dtype=float).reshape(1, 2)
        if robot_pos is not None and robot_force == "pedsim":
            opos = np.vstack([opos, np.asarray(robot_pos, dtype=float).reshape(1, 2)])
            ovel = np.vstack([ovel, rv])
            scale = np.append(scale, p.robot_pos_diff_scaling)
        f_soc = social_force(pos, vel, opos, ovel, p, scale, p.neighbor_range)
        f_obs = obstacle_force(pos, segments, circles, p)
        total = p.force_desired * f_des + p.force_social * f_soc + p.force_obstacle * f_obs
        if robot_pos is not None and robot_force == "power_law":
            total += robot_power_law_force(pos, vel, robot_pos, rv, robot_radius + p.robot_ttc_person_radius, p)
        total += self._group_forces(idx, e)
        if p.force_random > 0 and rng is not None:
            total += p.force_random * rng.standard_normal((idx.size, 2))
        acc[idx] = total
        return acc

    def _group_forces(self, idx: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Moussaid 2010 group gaze, coherence and repulsion (as pedsim_simulator) for movers ``idx``."""
        p = self.params
        out = np.zeros((idx.size, 2))
        g = self.group[idx]
        member = g >= 0
        if not member.any():
            return out
        sel = np.nonzero(member)[0]
        ids, inv = np.unique(g[sel], return_inverse=True)
        pos = self.pos[idx[sel]]
        cnt = np.bincount(inv, minlength=ids.size).astype(float)
        sx = np.bincount(inv, weights=pos[:, 0], minlength=ids.size)
        sy = np.bincount(inv, weights=pos[:, 1], minlength=ids.size)
        many = cnt[inv] > 1
        f = np.zeros((sel.size, 2))
        # coherence: towards the centre of mass, softened beyond (size - 1) / 2
        com = np.c_[sx[inv], sy[inv]] / cnt[inv, None]
        rel = com - pos
        rl = np.hypot(rel[:, 0], rel[:, 1])
        soft = 0.5 * (np.tanh(rl - 0.5 * (cnt[inv] - 1.0)) + 1.0)
        coh = rel / np.where(rl > 1e-9, rl, 1.0)[:, None] * soft[:, None]
        f += p.force_group_coherence * coh
        # gaze: turn so that the others' centre of mass stays within the vision angle
        others = (np.c_[sx[inv], sy[inv]] - pos) / np.maximum(cnt[inv] - 1.0, 1.0)[:, None] - pos
        on = np.hypot(others[:, 0], others[:, 1])
        ee = e[sel]
        cosang = np.clip((ee * others).sum(axis=1) / np.where(on > 1e-9, on, 1.0), -1.0, 1.0)
        ang = np.arccos(cosang)
        excess = np.where((on > 1e-9) & (ang > p.group_vision_angle), ang - p.group_vision_angle, 0.0)
        f += p.force_group_gaze * (-excess[:, None] * ee)
        # repulsion: members closer than two agent radii push apart
        dd = pos[:, None, :] - pos[None, :, :]
        dl = np.hypot(dd[..., 0], dd[..., 1])
        same = (inv[:, None] == inv[None, :]) & (dl < 2.0 * p.agent_radius) & (dl > 0)
        f += p.force_group_repulsion * (dd * same[..., None]).sum(axis=1)
        f[~many] = 0.0
        out[sel] = f
        return out

    def step(self, dt: float, segments: np.ndarray, circles: np.ndarray, robot_pos: Optional[np.ndarray] = None,
             robot_vel: Optional[np.ndarray] = None, rng: Optional[np.random.Generator] = None,
             robot_radius: float = 0.275, robot_force: str = "pedsim") -> None:
        """Advance every agent by ``dt`` seconds (explicit Euler as libpedsim, plus the wall guard)."""
        if self.n == 0:
            return
        p = self.params
        self._legs = None
        self._advance_waypoints()
        acc = self.forces(segments, circles, robot_pos, robot_vel, rng, robot_radius, robot_force)
        active = self.walking
        v = self.vel + dt * acc
        vmax = p.max_speed_factor * self.speed0
        sp = np.hypot(v[:, 0], v[:, 1])
        over = sp > vmax
        v[over] *= (vmax[over] / sp[over])[:, None]
        v[~active] = 0.0
        new = self.pos + dt * v
        blocked = np.zeros(self.n, dtype=bool)
        ai = np.nonzero(active)[0]
        if ai.size:
            if segments.shape[0]:
                blocked[ai] |= segments_intersect(self.pos[ai], new[ai], segments).any(axis=1)
            if circles.shape[0]:
                dc = np.hypot(new[ai, None, 0] - circles[None, :, 0], new[ai, None, 1] - circles[None, :, 1])
                blocked[ai] |= (dc < circles[None, :, 2] + p.body_radius).any(axis=1)
        new[blocked] = self.pos[blocked]
        v[blocked] = 0.0
        self.pos = new
        self.vel = v
        sp = np.hypot(v[:, 0], v[:, 1])
        turn = sp > 0.05
        self.yaw[turn] = np.arctan2(v[turn, 1], v[turn, 0])
        self.phase = np.mod(self.phase + 2.0 * np.pi * p.gait_frequency * dt * (sp > 0.05), 2.0 * np.pi)

    def legs(self) -> np.ndarray:
        """Leg centres (N, 2, 2) in ``map``: ``[:, 0]`` left leg, ``[:, 1]`` right leg (a copy)."""
        if self._legs is None:
            self._legs = self._compute_legs()
        return self._legs.copy()

    def _compute_legs(self) -> np.ndarray:
        p = self.params
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        fwd = np.stack([c, s], axis=1)
        left = np.stack([-s, c], axis=1)
        half = np.maximum(p.leg_half_spacing, self.leg_radii.max(axis=1) + 0.02)
        sp = np.hypot(self.vel[:, 0], self.vel[:, 1])
        amp = p.stride_amplitude * np.minimum(sp / 1.34, 1.3)
        swing = amp * np.sin(self.phase)
        legs = np.empty((self.n, 2, 2))
        legs[:, 0] = self.pos + half[:, None] * left + swing[:, None] * fwd
        legs[:, 1] = self.pos - half[:, None] * left - swing[:, None] * fwd
        return legs

    def leg_circles(self) -> np.ndarray:
        """All legs as circles (2N, 3) ``[x, y, r]`` for ray casting."""
        if self._legs is None:
            self._legs = self._compute_legs()
        return np.hstack([self._legs.reshape(-1, 2), self.leg_radii.reshape(-1, 1)])
