"""Ranges of the simulator's configuration (``config/sim.yaml``), checked before and after the
dataclasses of :mod:`.simulator` are built (issue 16: ``dt: 0`` ended in a traceback).

Fields without an explicit rule here get the rule of their default's type (a finite number, an
integer, a bool, a string): see :mod:`social_active_perception.config_checks`. A bad value raises
``ConfigError`` naming the section and key: ``"sim config [simulation] dt must be a finite number
> 0 and <= 1, got 0"``.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Mapping, Optional

from social_active_perception.config_checks import (
    NON_NEGATIVE,
    POSITIVE,
    PROBABILITY,
    ConfigError,
    Rule,
    check_fields,
    check_mapping,
    choice,
    integer,
    number,
)

MAX_SIM_BEAMS = 100000
"""Largest simulated laser (beams): the ray casting is linear in it; more is no real scanner."""

ANGLE = number(ge=-2.0 * math.pi, le=2.0 * math.pi)

RULES: Dict[str, Dict[str, Rule]] = {
    "simulation": {"dt": number(gt=0, le=1.0)},
    "laser": {
        "n_beams": integer(ge=2, le=MAX_SIM_BEAMS), "angle_min": ANGLE, "angle_max": ANGLE,
        "range_min": NON_NEGATIVE, "range_max": POSITIVE, "rate_hz": number(gt=0, le=1000.0),
        "noise_sigma": NON_NEGATIVE, "dropout_prob": PROBABILITY, "frame_id": Rule("str", nonempty=True),
    },
    "robot": {
        "v_min": number(le=0), "v_max": POSITIVE, "w_max": POSITIVE, "a_max": POSITIVE, "alpha_max": POSITIVE,
        "footprint_radius": POSITIVE, "cmd_timeout": NON_NEGATIVE,
    },
    "odometry": {"v_scale": number(gt=-1), "w_scale": number(gt=-1), "sigma_v": NON_NEGATIVE,
                 "sigma_w": NON_NEGATIVE},
    "localization": {"sigma_xy": NON_NEGATIVE, "sigma_yaw": NON_NEGATIVE, "correlation_time": POSITIVE},
    "people": {"leg_radius_mean": POSITIVE, "leg_radius_sigma": NON_NEGATIVE, "leg_radius_min": POSITIVE,
               "leg_radius_max": POSITIVE, "leg_radius_mode": choice("clip", "truncate")},
    "social_force": {
        "relaxation_time": POSITIVE, "agent_radius": POSITIVE, "sigma_obstacle": POSITIVE,
        "neighbor_range": POSITIVE, "speed_mean": POSITIVE, "speed_sigma": NON_NEGATIVE, "speed_min": POSITIVE,
        "speed_max": POSITIVE, "max_speed_factor": POSITIVE, "waypoint_radius": POSITIVE,
        "body_radius": NON_NEGATIVE, "stride_amplitude": NON_NEGATIVE, "gait_frequency": NON_NEGATIVE,
        "leg_half_spacing": POSITIVE, "group_vision_angle": number(gt=0, le=math.pi),
        "force_desired": NON_NEGATIVE, "force_social": NON_NEGATIVE, "force_obstacle": NON_NEGATIVE,
        "force_group_gaze": NON_NEGATIVE, "force_group_coherence": NON_NEGATIVE,
        "force_group_repulsion": NON_NEGATIVE, "force_random": NON_NEGATIVE, "lambda_importance": NON_NEGATIVE,
        "gamma": NON_NEGATIVE, "n": NON_NEGATIVE, "n_prime": NON_NEGATIVE, "robot_pos_diff_scaling": NON_NEGATIVE,
    },
}
"""Explicit rules per ``config/sim.yaml`` section and key."""

TOP_LEVEL = {"dt": RULES["simulation"]["dt"], "collide_with_people": Rule("bool"), "people_avoid_robot": Rule("bool"),
             "robot_social_force": Rule("str", nonempty=True), "robot_driven_speed": NON_NEGATIVE,
             "collision_release_distance": NON_NEGATIVE}


def _section_classes() -> Dict[str, Any]:
    from social_active_perception.sim.lidar import LaserConfig
    from social_active_perception.sim.pedestrians import SocialForceParams
    from social_active_perception.sim.robot import DiffDriveLimits, LocalizationError, OdometryNoise
    from social_active_perception.sim.simulator import PeopleConfig

    return {"laser": LaserConfig, "robot": DiffDriveLimits, "odometry": OdometryNoise,
            "localization": LocalizationError, "people": PeopleConfig, "social_force": SocialForceParams}


def _check_relations(where: str, values: Mapping[str, Any]) -> None:
    """Rules between keys of one section (after each key passed its own rule)."""
    v = dict(values)
    if where == "social_force" and "speed_min" in v and "speed_max" in v and not v["speed_min"] <= v["speed_max"]:
        raise ConfigError("sim config [social_force] needs speed_min <= speed_max, got %r, %r"
                          % (v["speed_min"], v["speed_max"]))


def check_sim_sections(data: Optional[Mapping[str, Any]]) -> None:
    """Check the raw sections of a ``config/sim.yaml`` mapping (before the dataclasses are built)."""
    data = dict(data or {})
    classes = _section_classes()
    for section, values in data.items():
        if values is None:
            continue
        if not isinstance(values, Mapping):
            raise ConfigError("sim config [%s] must be a mapping, got %r" % (section, values))
        where = "sim config [%s]" % section
        if section == "simulation":
            for key, value in values.items():
                if key in TOP_LEVEL:
                    TOP_LEVEL[key].check("%s %s" % (where, key), value)
        elif section in classes:
            check_mapping(values, classes[section], where, RULES.get(section))
            _check_relations(section, values)


def check_sim_config(cfg: Any) -> None:
    """Check a built :class:`.simulator.SimConfig` (a direct construction, e.g. ``SimConfig(dt=0)``)."""
    for key, rule in TOP_LEVEL.items():
        rule.check("sim config [simulation] %s" % key, getattr(cfg, key))
    for section in _section_classes():
        obj = getattr(cfg, section)
        check_fields(obj, "sim config [%s]" % section, RULES.get(section))
        _check_relations(section, vars(obj))
