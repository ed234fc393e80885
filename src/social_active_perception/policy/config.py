"""Parameters of the deterministic policy: named presets and the loader of config/policy.yaml."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any, Dict, List, Mapping, Optional

from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.policy.reward import REWARD_WEIGHTS
from social_active_perception.policy.utility import PRIORITIES

UTILITY_FORMS = ("joined", "piecewise", "saturating")


def _default_priorities() -> Dict[str, List[float]]:
    return {k: list(v) for k, v in PRIORITIES.items()}


def _default_reward_weights() -> Dict[str, List[List[float]]]:
    return {k: [list(r) for r in v] for k, v in REWARD_WEIGHTS.items()}


@dataclass(frozen=True)
class PolicyConfig:
    """All constants of the policy; the defaults are the thesis' worked examples (5.6.3).

    See config/policy.yaml for the meaning and source of every value.
    """

    scenario: str = "DISCOVER"
    priorities: Dict[str, List[float]] = field(default_factory=_default_priorities)
    reward_weights: Dict[str, List[List[float]]] = field(default_factory=_default_reward_weights)
    epsilon: float = 1e-15
    utility_form: str = "joined"
    piecewise_threshold: float = 0.5
    saturation_points: float = 8.0
    min_group_distance: float = 0.05
    distance_threshold: float = 2.4
    clustering_backend: str = "sklearn"
    association_radius: float = 0.45
    update_positions: bool = True
    first_id: int = 0
    mark_visited_on_failure: bool = True
    match_radius: float = 0.5
    approach_distance: float = 1.2
    scan_distance: float = 0.5
    scan_mode: str = "circle"
    feasible_goals: bool = False
    personal_space_radius: float = 1.2
    personal_space_includes_group: bool = True
    robot_radius: float = 0.35
    goal_clearance: float = 0.45
    unknown_is_occupied: bool = True
    n_angles: int = 36
    ring_step: float = 0.5
    n_rings: int = 4
    scan_samples: int = 32
    people_first: bool = False
    people_first_scenarios: str = "DANGER"
    people_approach_distance: float = 1.5
    people_first_attempts: int = 2
    people_first_min_confidence: float = 0.7
    people_view_change: float = 0.785398163397
    people_pass_clearance: float = 0.0
    people_need_sight: bool = True
    people_first_mode: str = "single"
    crowd_size: int = 6
    single_scenarios: str = "DANGER"
    view_step: float = 1.0
    view_range: float = 6.0
    view_half_fov: float = 1.75
    seed: int = 0

    def __post_init__(self) -> None:
        sc = str(self.scenario).upper()
        object.__setattr__(self, "scenario", sc)
        if sc not in self.priorities or sc not in self.reward_weights:
            raise ValueError("scenario %r needs priorities and reward_weights entries" % (sc,))
        for name, w in self.priorities.items():
            if len(w) != 3:
                raise ValueError("priorities[%s] must have 3 weights, got %r" % (name, w))
        for name, w in self.reward_weights.items():
            if len(w) != 2 or any(len(r) != 3 for r in w):
                raise ValueError("reward_weights[%s] must be a 2x3 matrix, got %r" % (name, w))
        if self.utility_form not in UTILITY_FORMS:
            raise ValueError("utility_form must be one of %s, got %r" % (UTILITY_FORMS, self.utility_form))
        for name in ("epsilon", "distance_threshold", "saturation_points"):
            if not getattr(self, name) > 0:
                raise ValueError("%s must be > 0" % name)
        for name in ("min_group_distance", "association_radius", "match_radius", "approach_distance",
                     "scan_distance", "personal_space_radius", "robot_radius", "goal_clearance", "ring_step",
                     "people_approach_distance", "people_view_change", "people_pass_clearance"):
            if not getattr(self, name) >= 0:
                raise ValueError("%s must be >= 0" % name)
        if self.people_first_mode not in PEOPLE_FIRST_MODES:
            raise ValueError("people_first_mode must be one of %s, got %r" % (PEOPLE_FIRST_MODES, self.people_first_mode))
        if int(self.crowd_size) != self.crowd_size or self.crowd_size < 1:
            raise ValueError("crowd_size must be an integer >= 1, got %r" % (self.crowd_size,))
        for name in ("view_step", "view_range", "view_half_fov"):
            if not getattr(self, name) > 0:
                raise ValueError("%s must be > 0" % name)

    @property
    def people_first_active(self) -> bool:
        """``people_first`` applies to this config's scenario (``people_first_scenarios``, comma separated)."""
        scenarios = [x.strip().upper() for x in self.people_first_scenarios.split(",") if x.strip()]
        return bool(self.people_first) and self.scenario in scenarios

    @property
    def scenario_priorities(self) -> List[float]:
        return list(self.priorities[self.scenario])

    @property
    def scenario_reward_weights(self) -> List[List[float]]:
        return [list(r) for r in self.reward_weights[self.scenario]]

    def to_dict(self) -> Dict[str, Any]:
        return asdict(self)


PEOPLE_FIRST_MODES = ("single", "view", "crowd")

PRESET_OVERRIDES: Dict[str, Dict[str, Any]] = {
    # Worked examples of thesis 5.6.3: approach to 1.2 m, random step 0.5 m (the field defaults).
    "thesis_examples": {"approach_distance": 1.2, "scan_distance": 0.5, "feasible_goals": False},
    # Table 5.23 (the experiments): distance_robot_group 3.6 m, distance_random_step 1.0 m.
    "table_5_23": {"approach_distance": 3.6, "scan_distance": 1.0, "feasible_goals": False},
    # Table 5.23 plus the map-aware goals of the future work (7.2).
    "social": {"approach_distance": 3.6, "scan_distance": 1.0, "feasible_goals": True},
    # social with the saturating group utility (not thesis): the scenario priorities can change the choice.
    "social_saturating": {"approach_distance": 3.6, "scan_distance": 1.0, "feasible_goals": True,
                          "utility_form": "saturating"},
    # social plus, in both scenarios, a short hop to the pose that sees most detected, unconfirmed people
    # again from a new viewpoint (people_first_mode "view"); not thesis.
    "social_confirm_view": {"approach_distance": 3.6, "scan_distance": 1.0, "feasible_goals": True,
                            "people_first": True, "people_first_scenarios": "DANGER,DISCOVER",
                            "people_first_mode": "view"},
    # social plus, in DANGER, first approaching detected people not yet confirmed (policy/confirmation.py).
    "social_confirm": {"approach_distance": 3.6, "scan_distance": 1.0, "feasible_goals": True, "people_first": True},
    # social_confirm with few people, social_confirm_view in a crowd (>= crowd_size unconfirmed people detected).
    "social_confirm_auto": {"approach_distance": 3.6, "scan_distance": 1.0, "feasible_goals": True,
                            "people_first": True, "people_first_scenarios": "DANGER,DISCOVER",
                            "people_first_mode": "crowd"},
}
"""What each named preset sets on top of the shared constants (config/policy.yaml ``presets``)."""

PRESETS: Dict[str, PolicyConfig] = {name: PolicyConfig(**ov) for name, ov in PRESET_OVERRIDES.items()}

DEFAULT_CONFIG_PATH = package_path("config", "policy.yaml")


def _coerce(values: Mapping[str, Any]) -> Dict[str, Any]:
    types = {f.name: f.type for f in fields(PolicyConfig)}
    unknown = sorted(set(values) - set(types))
    if unknown:
        raise ValueError("unknown policy parameter(s): %s" % ", ".join(unknown))
    coerced: Dict[str, Any] = {}
    for key, val in values.items():
        t = types[key]
        if t == "float":
            coerced[key] = float(val)
        elif t == "int":
            coerced[key] = int(val)
        elif t == "bool":
            if not isinstance(val, bool):
                raise ValueError("%s must be true/false, got %r" % (key, val))
            coerced[key] = val
        elif key == "priorities":
            coerced[key] = {str(k).upper(): [float(x) for x in v] for k, v in dict(val).items()}
        elif key == "reward_weights":
            coerced[key] = {str(k).upper(): [[float(x) for x in r] for r in v] for k, v in dict(val).items()}
        else:
            coerced[key] = str(val)
    return coerced


def config_from_mapping(values: Mapping[str, Any], overrides: Optional[Mapping[str, Any]] = None) -> PolicyConfig:
    """A config from a mapping shaped like config/policy.yaml, then ``overrides``.

    Precedence: field defaults < shared keys of ``values`` < the preset's keys (``presets[preset]``
    of ``values``, else :data:`PRESET_OVERRIDES`) < ``overrides``. ``preset`` may also be given in
    ``overrides``. Unknown keys raise ValueError (typos must not pass silently); numbers are
    coerced to the field type, so YAML ``1e-15`` (a string in YAML 1.1) is accepted.
    """
    values = dict(values)
    values.pop("confirmation", None)  # policy/confirmation.py reads it (load_confirmation_config)
    values.pop("window", None)  # perception/window.WindowConfig (policy/confirmation.load_window_config)
    overrides = dict(overrides or {})
    name = overrides.pop("preset", None) or values.pop("preset", None) or "thesis_examples"
    values.pop("preset", None)
    presets = values.pop("presets", None) or PRESET_OVERRIDES
    if name not in presets:
        raise ValueError("unknown policy preset %r (expected one of %s)" % (name, tuple(presets)))
    merged: Dict[str, Any] = {}
    merged.update(values)
    merged.update(dict(presets[name] or {}))
    merged.update(overrides)
    return PolicyConfig(**_coerce(merged))


def load_policy_config(path: Optional[str] = None, overrides: Optional[Mapping[str, Any]] = None) -> PolicyConfig:
    """Load ``config/policy.yaml`` (or ``path``), then apply ``overrides`` (e.g. ROS private params,
    ``{"preset": "table_5_23", "scenario": "DANGER"}``)."""
    return config_from_mapping(load_yaml(path or DEFAULT_CONFIG_PATH), overrides)
