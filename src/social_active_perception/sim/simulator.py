"""The ROS-free 2D simulator: world + people (social force) + TIAGo base + base laser.

Frames: ground truth in ``map``; odometry in ``odom``; scans in ``base_laser_link``; velocities
of the robot in ``base_footprint``. Time is simulated seconds from the last :meth:`Simulator.reset`.

Typical use (a ROS node or the learning environment wraps exactly this)::

    sim = Simulator.from_world("lab_queue", seed=3)
    sim.set_cmd(0.3, 0.0)          # a cmd_vel, stamped with sim.time
    for _ in range(20):
        sim.step()                 # config dt (0.05 s)
    ranges = sim.scan()            # np.float32 (626,)
    people = sim.people()          # ground truth

Randomness: one seed -> independent streams for the world draws (crowds, leg radii, speeds), the
social force noise, the laser noise, odometry/localisation noise, the people's appearance and their
sway / weight shifts (the last two only with ``people/model: realistic``), so e.g. calling
:meth:`scan` more or less often never changes how people move, and switching the body model never
changes where people walk.

People's bodies (what the laser sees) come from :mod:`.bodies`: the thesis' two circles (default)
or the ``realistic`` gait / stance / clothes model.

Collisions are accounted as *events* (:class:`CollisionEvent`, :attr:`Simulator.collision_events`):
one per contact between the robot's footprint and one thing (a wall polyline, an obstacle, a
person), counted when the contact starts and not again until the footprint is
``collision_release_distance`` clear of that thing. The cause of a contact with a person is decided
when it starts: ``robot_person`` when the robot's velocity component towards the contact point
exceeds ``robot_driven_speed`` (the robot drove into the person), else ``person_robot`` (a person
walked into a stopped or slow robot). Every contact with static geometry is ``robot_object``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.sim.bodies import (
    AppearanceParams,
    BodyConfig,
    BodyGeometry,
    GaitParams,
    RealisticBodies,
    StanceParams,
    body_config_from_dict,
)
from social_active_perception.sim.config_rules import check_sim_config, check_sim_sections
from social_active_perception.sim.geometry.raycast import point_segment_distance
from social_active_perception.sim.lidar import Laser, LaserConfig
from social_active_perception.sim.pedestrians import (
    ROBOT_FORCES,
    Pedestrians,
    SocialForceParams,
    draw_desired_speeds,
)
from social_active_perception.sim.robot import (
    DiffDrive,
    DiffDriveLimits,
    Localization,
    LocalizationError,
    Odometry,
    OdometryNoise,
)
from social_active_perception.sim.world import World, WorldError, load_world


@dataclass
class PeopleConfig:
    """Leg radius template (thesis 4.2 / 6.2) and how it is limited; the body model (:mod:`.bodies`)."""

    leg_radius_mean: float = 0.0666
    leg_radius_sigma: float = 0.0541
    leg_radius_min: float = 0.04
    leg_radius_max: float = 0.10
    leg_radius_mode: str = "clip"
    model: str = "two_circles"
    scan_height: float = 0.10
    gait: GaitParams = field(default_factory=GaitParams)
    stance: StanceParams = field(default_factory=StanceParams)
    appearance: AppearanceParams = field(default_factory=AppearanceParams)

    @property
    def body(self) -> BodyConfig:
        return BodyConfig(self.model, self.gait, self.stance, self.appearance, self.scan_height)


@dataclass
class SimConfig:
    """All simulator parameters (see ``config/sim.yaml``)."""

    dt: float = 0.05
    collide_with_people: bool = True
    people_avoid_robot: bool = True
    robot_social_force: str = "pedsim"
    robot_driven_speed: float = 0.1
    collision_release_distance: float = 0.1
    laser: LaserConfig = field(default_factory=LaserConfig)
    robot: DiffDriveLimits = field(default_factory=DiffDriveLimits)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    localization: LocalizationError = field(default_factory=LocalizationError)
    people: PeopleConfig = field(default_factory=PeopleConfig)
    social_force: SocialForceParams = field(default_factory=SocialForceParams)

    def __post_init__(self) -> None:
        check_sim_config(self)  # ranges: sim/config_rules.py (e.g. dt > 0)


def _dc_from(cls, d: Optional[Dict[str, Any]], section: str):
    d = dict(d or {})
    names = set(cls.__dataclass_fields__)
    bad = sorted(set(d) - names)
    if bad:
        raise ValueError("sim config [%s]: unknown key(s) %s (allowed: %s)" % (section, bad, sorted(names)))
    return cls(**d)


def sim_config_from_dict(data: Optional[Dict[str, Any]]) -> SimConfig:
    """Build a :class:`SimConfig` from a mapping shaped like ``config/sim.yaml``."""
    data = dict(data or {})
    sections = {"simulation", "laser", "robot", "odometry", "localization", "people", "social_force"}
    bad = sorted(set(data) - sections)
    if bad:
        raise ValueError("sim config: unknown section(s) %s (allowed: %s)" % (bad, sorted(sections)))
    check_sim_sections(data)  # every key's range, named, before the dataclasses are built
    sim = dict(data.get("simulation") or {})
    top = {k: sim.pop(k) for k in ("dt", "collide_with_people", "people_avoid_robot", "robot_social_force",
                                   "robot_driven_speed", "collision_release_distance") if k in sim}
    if sim:
        raise ValueError("sim config [simulation]: unknown key(s) %s" % sorted(sim))
    if top.get("robot_social_force", "pedsim") not in ROBOT_FORCES:
        raise ValueError("sim config [simulation]: robot_social_force must be one of %s" % ", ".join(ROBOT_FORCES))
    for k in ("robot_driven_speed", "collision_release_distance"):
        if k in top and not float(top[k]) >= 0:
            raise ValueError("sim config [simulation]: %s must be >= 0" % k)
    raw_people = dict(data.get("people") or {})
    body = body_config_from_dict(raw_people.pop("model", "two_circles"), raw_people.pop("gait", None),
                                 raw_people.pop("stance", None), raw_people.pop("appearance", None),
                                 raw_people.pop("scan_height", 0.10))
    people = _dc_from(PeopleConfig, raw_people, "people")
    people = dataclasses.replace(people, model=body.model, gait=body.gait, stance=body.stance,
                                 appearance=body.appearance, scan_height=body.scan_height)
    if people.leg_radius_mode not in ("clip", "truncate"):
        raise ValueError("sim config [people]: leg_radius_mode must be clip or truncate")
    if not 0 < people.leg_radius_min < people.leg_radius_max:
        raise ValueError("sim config [people]: need 0 < leg_radius_min < leg_radius_max")
    return SimConfig(
        laser=LaserConfig.from_dict(data.get("laser")),
        robot=_dc_from(DiffDriveLimits, data.get("robot"), "robot"),
        odometry=_dc_from(OdometryNoise, data.get("odometry"), "odometry"),
        localization=_dc_from(LocalizationError, data.get("localization"), "localization"),
        people=people,
        social_force=SocialForceParams.from_dict(data.get("social_force")),
        **top,
    )


def load_sim_config(path: Optional[str] = None) -> SimConfig:
    """Load ``config/sim.yaml`` (or ``path``); errors name the file."""
    path = path or package_path("config", "sim.yaml")
    try:
        return sim_config_from_dict(load_yaml(path))
    except (ValueError, TypeError) as exc:
        raise ValueError("%s: %s" % (path, exc)) from exc


def draw_leg_radii(rng: np.random.Generator, n: int, cfg: PeopleConfig) -> np.ndarray:
    """One leg radius per person from N(mean, sigma), clipped or truncated to [min, max] (n,)."""
    r = rng.normal(cfg.leg_radius_mean, cfg.leg_radius_sigma, size=n)
    if cfg.leg_radius_mode == "truncate":
        bad = (r < cfg.leg_radius_min) | (r > cfg.leg_radius_max)
        for _ in range(1000):
            if not bad.any():
                break
            r[bad] = rng.normal(cfg.leg_radius_mean, cfg.leg_radius_sigma, size=int(bad.sum()))
            bad = (r < cfg.leg_radius_min) | (r > cfg.leg_radius_max)
    return np.clip(r, cfg.leg_radius_min, cfg.leg_radius_max)


@dataclass
class PeopleState:
    """Ground truth of all people (``map`` frame), as published on ``sim/people``."""

    ids: np.ndarray          # (N,) uint32
    kinds: List[str]         # standing | queue | group | walking
    group_ids: np.ndarray    # (N,) int32, -1 = not in a group
    positions: np.ndarray    # (N, 2) body centre
    yaws: np.ndarray         # (N,) heading
    velocities: np.ndarray   # (N, 2) m/s
    legs: np.ndarray         # (N, 2, 2) leg centres [left, right]
    leg_radii: np.ndarray    # (N, 2) (realistic model: the mean of each leg's semi-axes)
    bodies: Optional[BodyGeometry] = None  # the full outline (legs, skirts, coats, bags), map frame
    appearance: List[str] = field(default_factory=list)  # e.g. "trousers+bag"; "two_circles" (thesis)

    def __len__(self) -> int:
        return int(self.ids.shape[0])


COLLISION_CAUSES = ("robot_object", "robot_person", "person_robot")
"""Causes of a :class:`CollisionEvent` (see the module docstring)."""


@dataclass
class CollisionEvent:
    """One contact of the robot's footprint with one thing, recorded when it starts (``map`` frame).

    ``cause`` in :data:`COLLISION_CAUSES`; ``other`` names the thing (``wall``, the obstacle's kind or
    ``person``), ``other_id`` its index (wall polyline, obstacle in ``world.obstacles``, person id;
    -1 = unknown static geometry); ``robot_speed`` the robot's velocity component towards the contact
    (m/s, at the start of the step), ``other_speed`` the person's velocity component towards the robot
    (0 for static things); ``position`` the robot's ``[x, y]``.
    """

    time: float
    cause: str
    other: str
    other_id: int
    robot_speed: float
    other_speed: float
    position: Tuple[float, float]

    def to_dict(self) -> Dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class OdometryState:
    """What ``mobile_base_controller/odom`` reports: pose in ``odom``, twist in ``base_footprint``."""

    x: float
    y: float
    yaw: float
    v: float
    w: float


def _sample_free_point(rng: np.random.Generator, world: World, area: Sequence[float], clearance: float,
                       avoid: np.ndarray, avoid_dist: float, tries: int = 400) -> Optional[np.ndarray]:
    xmin, ymin, xmax, ymax = area
    for _ in range(max(1, tries // 40)):
        cand = np.c_[rng.uniform(xmin, xmax, 40), rng.uniform(ymin, ymax, 40)]
        ok = world.clearance(cand) >= clearance
        if avoid.shape[0]:
            dmin = np.hypot(cand[:, None, 0] - avoid[None, :, 0], cand[:, None, 1] - avoid[None, :, 1]).min(axis=1)
            ok &= dmin >= avoid_dist
        if ok.any():
            return cand[int(np.argmax(ok))]
    return None


class Simulator:
    """The simulator core. See the module docstring; all public state is read through methods/properties.

    Public API (for ``stage_sim_node`` and the learning env):

    * ``Simulator(world, config=None, seed=0)``, ``Simulator.from_world(name_or_path, config=None, seed=0)``
    * ``reset(seed=None)``, ``step(dt=None, cmd_v=None, cmd_w=None) -> bool`` (collision this step),
      ``set_cmd(v, w)``, ``teleport(x, y, yaw)``
    * ``scan() -> np.float32 (n_beams,)``, ``laser`` (``.config`` has the LaserScan geometry)
    * ``time``, ``robot_pose`` (map), ``robot_velocity`` (v, w), ``odometry()``, ``map_to_odom()``,
      ``laser_pose()`` (map), ``collision``, ``collision_count`` (steps with the flag set),
      ``collision_events`` (contacts, :class:`CollisionEvent`), ``last_collision_events`` (those of
      the last step), ``collision_counts()`` (events per cause), ``body_geometry()``
    * ``people() -> PeopleState``, ``occupancy_grid(resolution=None) -> OccupancyGrid``,
      ``world.walls`` / ``world.obstacles`` for markers
    """

    def __init__(self, world: World, config: Optional[SimConfig] = None, seed: Optional[int] = 0):
        self.world = world
        self.config = config or load_sim_config()
        self.laser = Laser(self.config.laser)
        self._grids: Dict[float, OccupancyGrid] = {}
        self.seed = seed
        self.reset(seed)

    @classmethod
    def from_world(cls, name_or_path: Union[str, World], config: Optional[Union[SimConfig, str]] = None,
                   seed: Optional[int] = 0) -> Simulator:
        """Build from a shipped world name or a YAML path; ``config`` may be a SimConfig or a YAML path."""
        world = name_or_path if isinstance(name_or_path, World) else load_world(name_or_path)
        if isinstance(config, str):
            config = load_sim_config(config)
        return cls(world, config, seed)

    # ------------------------------------------------------------------ reset
    def reset(self, seed: Optional[int] = None) -> None:
        """Restart from the world's initial state; ``seed=None`` reuses the last seed."""
        if seed is not None:
            self.seed = seed
        ss = np.random.SeedSequence(self.seed)
        # children are numbered: the first four are the streams this simulator always had
        world_ss, sfm_ss, laser_ss, odom_ss, look_ss, gait_ss = ss.spawn(6)
        self._rng_world = np.random.default_rng(world_ss)
        self._rng_sfm = np.random.default_rng(sfm_ss)
        self._rng_laser = np.random.default_rng(laser_ss)
        self._rng_odom = np.random.default_rng(odom_ss)
        self._rng_look = np.random.default_rng(look_ss)
        self._rng_gait = np.random.default_rng(gait_ss)
        self.time = 0.0
        self.robot = DiffDrive(self.world.robot_start, self.config.robot)
        self.odom = Odometry(self.config.odometry)
        self.localization = Localization(self.config.localization)
        self.localization.reset(self._rng_odom)
        self.collision = False
        self.collision_count = 0
        self.collision_events: List[CollisionEvent] = []
        self.last_collision_events: List[CollisionEvent] = []
        self._build_people()
        self._static_entities = _static_entities(self.world)
        self._contacts: set = set()
        self._contacts = self._touching(self.robot.pose)  # contacts at the start are not events

    def _build_people(self) -> None:
        w = self.world
        rng = self._rng_world
        cfg = self.config
        pos: List[np.ndarray] = []
        yaw: List[float] = []
        kinds: List[str] = []
        group: List[int] = []
        routes: List[np.ndarray] = []
        loops: List[bool] = []
        speeds: List[float] = []
        leg_override: List[float] = []
        for p in w.people:
            pos.append(p.position)
            yaw.append(p.yaw)
            kinds.append(p.kind)
            group.append(p.group)
            routes.append(p.waypoints if p.waypoints is not None else np.zeros((0, 2)))
            loops.append(p.loop)
            speeds.append(np.nan if p.speed is None else p.speed)
            leg_override.append(np.nan if p.leg_radius is None else p.leg_radius)
        placed = np.array(pos).reshape(-1, 2)
        avoid = np.vstack([placed, w.robot_start[None, :2]])
        for crowd in w.crowds:
            for _ in range(crowd.count):
                route: List[np.ndarray] = []
                for _attempt in range(20):  # a start with no free waypoint in sight is drawn again
                    start = _sample_free_point(rng, w, crowd.area, 0.5, avoid, 0.8)
                    if start is None:
                        raise WorldError("%s: %s: cannot place %d people in area %s (too crowded)"
                                         % (w.source, crowd.key, crowd.count, list(crowd.area)))
                    route = [start]
                    for _k in range(crowd.n_waypoints - 1):
                        nxt = None
                        for _t in range(30):
                            cand = _sample_free_point(rng, w, crowd.area, 0.5, np.zeros((0, 2)), 0.0)
                            if cand is not None and w.line_of_sight(route[-1][None], cand[None])[0]:
                                nxt = cand
                                break
                        if nxt is None:
                            break
                        route.append(nxt)
                    if len(route) >= 2:
                        break
                if len(route) < 2:
                    raise WorldError("%s: %s: no free waypoint in sight of %s" % (w.source, crowd.key, start.tolist()))
                r = np.array(route)
                r = np.vstack([r, r[-2:0:-1]]) if len(r) > 2 else r  # back and forth: every leg is free
                d = r[1] - r[0]
                pos.append(start)
                yaw.append(math.atan2(d[1], d[0]))
                kinds.append("walking")
                group.append(-1)
                routes.append(r)
                loops.append(True)
                speeds.append(np.nan)
                leg_override.append(np.nan)
                avoid = np.vstack([avoid, start[None]])
        n = len(pos)
        self._kinds = kinds
        wmax = max([len(r) for r in routes] + [0])
        wps = np.zeros((n, wmax, 2))
        nwp = np.zeros(n, dtype=np.int64)
        for i, r in enumerate(routes):
            wps[i, : len(r)] = r
            nwp[i] = len(r)
        v0 = draw_desired_speeds(rng, n, cfg.social_force)
        sp = np.array(speeds, dtype=float).reshape(n)
        v0 = np.where(np.isfinite(sp), sp, v0)
        radii = draw_leg_radii(rng, n, cfg.people)
        lo = np.array(leg_override, dtype=float).reshape(n)
        radii = np.where(np.isfinite(lo), lo, radii)
        phase = rng.uniform(0.0, 2.0 * np.pi, size=n)
        walking = nwp >= 2
        self.peds = Pedestrians(np.array(pos).reshape(n, 2), np.array(yaw).reshape(n), v0, walking,
                                np.array(group, dtype=np.int64).reshape(n), wps, nwp, np.array(loops, dtype=bool),
                                np.repeat(radii[:, None], 2, axis=1), cfg.social_force, phase)
        self.bodies: Optional[RealisticBodies] = None
        if cfg.people.model == "realistic":
            self.bodies = RealisticBodies(cfg.people.body, n, self._rng_look, phase)
        self._geometry: Optional[BodyGeometry] = None

    # ------------------------------------------------------------------ control
    def set_cmd(self, v: float, w: float) -> None:
        """A ``cmd_vel`` (m/s, rad/s in ``base_footprint``) received now; expires after ``cmd_timeout``."""
        self.robot.set_cmd(v, w, self.time)

    def teleport(self, x: float, y: float, yaw: float) -> None:
        """Move the robot to ``(x, y, yaw)`` in ``map`` and stop it (odometry keeps counting).

        Contacts at the new pose are not collision events (nobody drove into anything)."""
        self.robot.pose = np.array([x, y, yaw], dtype=float)
        self.robot.stop()
        self._contacts = self._touching(self.robot.pose)

    # ------------------------------------------------------------------ people geometry
    def body_geometry(self) -> BodyGeometry:
        """Every person's outline at laser height now (``map``): legs, skirts, coats, bags."""
        if self._geometry is None:
            pd = self.peds
            if self.bodies is None:
                self._geometry = BodyGeometry.from_circles(pd.legs(), pd.leg_radii)
            else:
                self._geometry = self.bodies.geometry(pd.pos, pd.yaw, np.hypot(pd.vel[:, 0], pd.vel[:, 1]))
        return self._geometry

    def _people_clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance (P, N) from points (P, 2) to each person's outline (legs, clothes, bags)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.bodies is None:  # the thesis' circles, exactly as before
            legs = self.peds.leg_circles()
            d = np.hypot(legs[None, :, 0] - p[:, 0:1], legs[None, :, 1] - p[:, 1:2]) - legs[None, :, 2]
            return d.reshape(p.shape[0], -1, 2).min(axis=2)
        # exact within 1 m of the footprint (more than any contact or release test needs); beyond, a
        # lower bound from each person's static bound, without building the outlines at all
        near = self.config.robot.footprint_radius + self.config.collision_release_distance + 1.0
        pd = self.peds
        lower = np.hypot(pd.pos[None, :, 0] - p[:, 0:1], pd.pos[None, :, 1] - p[:, 1:2]) - self.bodies.bound[None, :]
        if self._geometry is None and np.all(lower > near):
            return lower
        return self.body_geometry().near_distances(p, near)

    def _clearances(self, *poses: np.ndarray) -> List[Tuple[float, np.ndarray]]:
        """Footprint clearance at each pose to all static geometry and to each person (N,) (negative =
        overlap); people count only with ``collide_with_people``."""
        fr = self.config.robot.footprint_radius
        n = self.peds.n
        if self.config.collide_with_people and n:
            people = self._people_clearance(np.array([q[:2] for q in poses])) - fr
        else:
            people = np.full((len(poses), n), np.inf)
        out = []
        w = self.world
        for k, pose in enumerate(poses):
            p = pose[None, :2]
            d = math.inf
            if w.static_segments.shape[0]:
                d = min(d, float(point_segment_distance(p, w.static_segments).min()))
            if w.static_circles.shape[0]:
                c = w.static_circles
                d = min(d, float((np.hypot(c[:, 0] - p[0, 0], c[:, 1] - p[0, 1]) - c[:, 2]).min()))
            out.append((d - fr, people[k]))
        return out

    @staticmethod
    def _min_clearance(clear: Tuple[float, np.ndarray]) -> float:
        return min(clear[0], float(clear[1].min())) if clear[1].size else clear[0]

    # ------------------------------------------------------------------ collision accounting
    def _entity_clearance(self, pose: np.ndarray) -> np.ndarray:
        """Footprint clearance to each static entity (walls polyline, obstacle) at ``pose`` (E,)."""
        p = pose[:2]
        ent = self._static_entities
        d = np.full(len(ent.names), np.inf)
        if ent.segments.shape[0]:
            np.minimum.at(d, ent.segment_owner, point_segment_distance(p[None], ent.segments)[0])
        if ent.circles.shape[0]:
            c = ent.circles
            np.minimum.at(d, ent.circle_owner, np.hypot(c[:, 0] - p[0], c[:, 1] - p[1]) - c[:, 2])
        return d - self.config.robot.footprint_radius

    def _touching(self, pose: np.ndarray, clear: Optional[Tuple[float, np.ndarray]] = None) -> set:
        """Keys ``("static", entity)`` / ``("person", id)`` of what the footprint touches at ``pose``."""
        d_static, d_people = self._clearances(pose)[0] if clear is None else clear
        out = {("person", int(k)) for k in np.nonzero(d_people < 0.0)[0]}
        if d_static < 0.0:
            hit = np.nonzero(self._entity_clearance(pose) < 0.0)[0]
            out.update(("static", int(k)) for k in hit)
            if hit.size == 0:
                out.add(("static", -1))  # geometry the entity table does not know
        return out

    def _account_collisions(self, pose_before: np.ndarray, v_before: float, clear: Tuple[float, np.ndarray],
                            proposed: Optional[np.ndarray], clear_proposed: Optional[Tuple[float, np.ndarray]]) -> None:
        """New contacts -> events with their cause; a contact ends when clear by the release distance.

        ``clear`` are the clearances at the robot's pose after the step; ``proposed`` / ``clear_proposed``
        the pose the motion was blocked at (None when it was not blocked)."""
        cfg = self.config
        pose = self.robot.pose
        touching = self._touching(pose, clear)
        if proposed is not None:
            touching |= self._touching(proposed, clear_proposed)
        self.last_collision_events = []
        new = touching - self._contacts
        if new:
            th = pose_before[2]
            v_robot = np.array([v_before * math.cos(th), v_before * math.sin(th)])
            ref = pose if proposed is None else proposed
            geo_q: Optional[np.ndarray] = None
            for kind, idx in sorted(new):
                where = (float(pose[0]), float(pose[1]))
                if kind == "person":
                    if geo_q is None:
                        geo_q = self.body_geometry().closest_points(ref[:2])[1]
                    normal = geo_q[idx] - pose_before[:2]
                    nn = float(np.hypot(*normal))
                    normal = normal / nn if nn > 1e-9 else np.array([math.cos(th), math.sin(th)])
                    rs = float(v_robot @ normal)
                    ps = float(-(self.peds.vel[idx] @ normal))
                    cause = "robot_person" if rs > cfg.robot_driven_speed else "person_robot"
                    ev = CollisionEvent(self.time, cause, "person", idx, rs, ps, where)
                else:
                    ent = self._static_entities
                    name, oid = (ent.names[idx], int(ent.ids[idx])) if idx >= 0 else ("static", -1)
                    ev = CollisionEvent(self.time, "robot_object", name, oid, float(abs(v_before)), 0.0, where)
                self.last_collision_events.append(ev)
            self.collision_events.extend(self.last_collision_events)
        # a contact lasts until the footprint is release-distance clear of the thing
        keep = set(touching)
        old = self._contacts - touching
        if old:
            d_static, d_people = clear
            release = cfg.collision_release_distance
            d_ent = self._entity_clearance(pose) if d_static < release else None
            for kind, idx in old:
                if kind == "person":
                    d = d_people[idx]
                else:
                    d = d_static if (idx < 0 or d_ent is None) else d_ent[idx]
                if d < release:
                    keep.add((kind, idx))
        self._contacts = keep

    def collision_counts(self) -> Dict[str, int]:
        """Collision events since the last reset per cause (:data:`COLLISION_CAUSES`)."""
        out = {c: 0 for c in COLLISION_CAUSES}
        for ev in self.collision_events:
            out[ev.cause] += 1
        return out

    def step(self, dt: Optional[float] = None, cmd_v: Optional[float] = None, cmd_w: Optional[float] = None) -> bool:
        """Advance the world by ``dt`` (default ``config.dt``); optional new command first.

        Returns the collision flag of this step: the robot's motion was blocked (it stops, velocities
        zeroed, pose kept) or its footprint touches an obstacle or a leg.
        """
        if cmd_v is not None or cmd_w is not None:
            self.set_cmd(0.0 if cmd_v is None else cmd_v, 0.0 if cmd_w is None else cmd_w)
        dt = float(self.config.dt if dt is None else dt)
        if not dt > 0:
            raise ValueError("dt must be > 0, got %r" % (dt,))
        w = self.world
        r = self.robot
        th = r.pose[2]
        if self.config.people_avoid_robot:
            rpos = r.pose[:2]
            rvel = np.array([r.v * math.cos(th), r.v * math.sin(th)])
        else:
            rpos = rvel = None
        self.peds.step(dt, w.static_segments, w.static_circles, rpos, rvel, self._rng_sfm,
                       robot_radius=self.config.robot.footprint_radius, robot_force=self.config.robot_social_force)
        if self.bodies is not None:
            self.bodies.step(dt, np.hypot(self.peds.vel[:, 0], self.peds.vel[:, 1]), self._rng_gait)
        self._geometry = None
        v_old, w_old = r.v, r.w
        pose_before = r.pose.copy()
        pose, v_new, w_new = r.propose(dt, self.time)
        clear_now, clear_new = self._clearances(r.pose, pose)
        now_clear = self._min_clearance(clear_now)
        new_clear = self._min_clearance(clear_new)
        blocked = new_clear < 0.0 and new_clear < now_clear
        if blocked:
            r.stop()
            self.odom.update(0.0, 0.0, 0.0, 0.0, dt, self._rng_odom)
        else:
            r.commit(pose, v_new, w_new)
            self.odom.update(0.5 * (v_old + v_new), 0.5 * (w_old + w_new), v_new, w_new, dt, self._rng_odom)
        self.localization.update(dt, self._rng_odom)
        self.time += dt
        self.collision = bool(blocked or new_clear < 0.0)  # blocked, or moving away but still touching
        self.collision_count += int(self.collision)
        if blocked:
            self._account_collisions(pose_before, v_old, clear_now, pose, clear_new)
        else:
            self._account_collisions(pose_before, v_old, clear_new, None, None)
        return self.collision

    # ------------------------------------------------------------------ sensing / state
    def scan(self) -> np.ndarray:
        """Laser ranges (n_beams,) float32 in ``base_laser_link`` at the current state (inf = no return)."""
        segments, static_circles = self.world.laser_scene(self.laser_pose())  # furniture legs, glass (sim/world.py)
        if self.bodies is None:  # the thesis' circles, exactly as before
            circles = np.vstack([static_circles, self.peds.leg_circles()])
            return self.laser.scan(self.robot.pose, segments, circles, self._rng_laser)
        geo = self.body_geometry()
        return self.laser.scan(self.robot.pose, np.vstack([segments, geo.cast_segments()]), static_circles,
                               self._rng_laser, ellipses=geo.cast_ellipses())

    @property
    def robot_pose(self) -> np.ndarray:
        """True ``base_footprint`` pose ``[x, y, yaw]`` in ``map``."""
        return self.robot.pose.copy()

    @property
    def robot_velocity(self) -> Tuple[float, float]:
        """True ``(v, w)`` of the base in ``base_footprint``."""
        return self.robot.v, self.robot.w

    def laser_pose(self) -> np.ndarray:
        """True ``base_laser_link`` pose in ``map``."""
        return self.laser.sensor_pose(self.robot.pose)

    def odometry(self) -> OdometryState:
        """Odometry: ``base_footprint`` in ``odom`` and the measured twist."""
        p = self.odom.pose
        return OdometryState(float(p[0]), float(p[1]), float(p[2]), float(self.odom.v), float(self.odom.w))

    def map_to_odom(self) -> np.ndarray:
        """``map -> odom`` transform ``[x, y, yaw]`` (exact or with the localisation error)."""
        return self.localization.map_to_odom(self.robot.pose, self.odom.pose)

    def people(self) -> PeopleState:
        """Ground truth of every person."""
        pd = self.peds
        n = pd.n
        return PeopleState(
            ids=np.arange(n, dtype=np.uint32),
            kinds=list(self._kinds),
            group_ids=pd.group.astype(np.int32),
            positions=pd.pos.copy(),
            yaws=pd.yaw.copy(),
            velocities=pd.vel.copy(),
            legs=self.body_geometry().ellipses[:, :2, :2].copy(),
            leg_radii=pd.leg_radii.copy() if self.bodies is None
            else RealisticBodies.equivalent_radii(self.body_geometry()),
            bodies=self.body_geometry(),
            appearance=["two_circles"] * n if self.bodies is None else self.bodies.labels(),
        )

    # ------------------------------------------------------------------ map
    def occupancy_grid(self, resolution: Optional[float] = None) -> OccupancyGrid:
        """The static world (walls and obstacles, no people) rasterised over ``world.bounds``."""
        res = float(resolution or self.world.resolution)
        if res not in self._grids:
            self._grids[res] = rasterize(self.world, res)
        return self._grids[res]


@dataclass
class _StaticEntities:
    """Static geometry by thing, for naming collision partners: ``names[k]`` is ``wall`` or the kind,
    ``ids[k]`` the index of that wall polyline / obstacle in the world."""

    names: List[str]
    ids: List[int]
    segments: np.ndarray
    segment_owner: np.ndarray
    circles: np.ndarray
    circle_owner: np.ndarray


def _static_entities(world: World) -> _StaticEntities:
    """Walls (one entity per polyline) and obstacles (one per entry of ``world.obstacles``)."""
    names: List[str] = []
    ids: List[int] = []
    segs: List[np.ndarray] = []
    seg_owner: List[int] = []
    circ: List[List[float]] = []
    circ_owner: List[int] = []
    for i, wall in enumerate(world.walls):
        if len(wall) >= 2:
            s = np.hstack([wall[:-1], wall[1:]])
            segs.append(s)
            seg_owner += [len(names)] * s.shape[0]
            names.append("wall")
            ids.append(i)
    for i, o in enumerate(world.obstacles):
        if o.shape == "circle":
            circ.append([float(o.center[0]), float(o.center[1]), float(o.radius)])
            circ_owner.append(len(names))
        else:
            s = o.segments()
            segs.append(s)
            seg_owner += [len(names)] * s.shape[0]
        names.append(str(o.kind))
        ids.append(i)
    return _StaticEntities(names, ids, np.vstack(segs) if segs else np.zeros((0, 4)), np.array(seg_owner, dtype=np.int64),
                           np.asarray(circ, dtype=float).reshape(-1, 3), np.array(circ_owner, dtype=np.int64))


def rasterize(world: World, resolution: float) -> OccupancyGrid:
    """Occupancy grid of the static world: a cell is occupied (100) when a wall passes through it or
    its centre lies within half a cell of an obstacle; else free (0)."""
    xmin, ymin, xmax, ymax = world.bounds
    res = float(resolution)
    wdt = int(math.ceil((xmax - xmin) / res - 1e-9))
    hgt = int(math.ceil((ymax - ymin) / res - 1e-9))
    grid = np.zeros((hgt, wdt), dtype=np.int8)

    def mark(px: np.ndarray, py: np.ndarray) -> None:
        ix = np.floor((px - xmin) / res).astype(np.int64)
        iy = np.floor((py - ymin) / res).astype(np.int64)
        ok = (ix >= 0) & (ix < wdt) & (iy >= 0) & (iy < hgt)
        grid[iy[ok], ix[ok]] = 100

    segs = world.static_segments
    if segs.shape[0]:
        length = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
        n = np.maximum(2, np.ceil(length / (0.25 * res)).astype(np.int64) + 1)
        sid = np.repeat(np.arange(segs.shape[0]), n)
        offs = np.cumsum(n) - n
        t = (np.arange(int(n.sum())) - np.repeat(offs, n)) / np.repeat(n - 1, n)
        s = segs[sid]
        mark(s[:, 0] + t * (s[:, 2] - s[:, 0]), s[:, 1] + t * (s[:, 3] - s[:, 1]))
    cx = xmin + (np.arange(wdt) + 0.5) * res
    cy = ymin + (np.arange(hgt) + 0.5) * res
    for o in world.obstacles:  # few obstacles: a loop over them (not over beams/points) is fine
        ext = (o.radius if o.shape == "circle" else 0.5 * math.hypot(*o.size)) + res
        x0, x1 = np.searchsorted(cx, [o.center[0] - ext, o.center[0] + ext])
        y0, y1 = np.searchsorted(cy, [o.center[1] - ext, o.center[1] + ext])
        if x1 <= x0 or y1 <= y0:
            continue
        gx, gy = np.meshgrid(cx[x0:x1], cy[y0:y1])
        if o.shape == "circle":
            inside = np.hypot(gx - o.center[0], gy - o.center[1]) <= o.radius + 0.5 * res
        else:
            c, s = math.cos(o.yaw), math.sin(o.yaw)
            dx, dy = gx - o.center[0], gy - o.center[1]
            lx, ly = dx * c + dy * s, -dx * s + dy * c
            inside = (np.abs(lx) <= 0.5 * o.size[0] + 0.5 * res) & (np.abs(ly) <= 0.5 * o.size[1] + 0.5 * res)
        sub = grid[y0:y1, x0:x1]
        sub[inside] = 100
    return OccupancyGrid(data=grid, resolution=res, origin=(xmin, ymin))
