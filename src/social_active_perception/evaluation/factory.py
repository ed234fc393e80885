"""Build the perception pipeline and the goal policies of an in-process run by name (ROS-free).

Shared by the campaign CLI (evaluation/experiments.py) and the learning code (expert runs of
learning/policy_learning.py, learning/report.py): it imports neither, so none of them imports the
other through it. ``opts`` is the options dict of ``run_experiments`` (keys used here: ``detection``,
``checkpoint``, ``hybrid``, ``classifier``, ``policy_preset``, ``confirmation``).

Policy names: ``deterministic`` (preset ``opts["policy_preset"]``), ``deterministic@<preset>``,
the baselines ``static``, ``random``, ``nearest``, ``coverage`` (evaluation/coverage.py: exploration
that never looks at detections). The learned policies (``learned``, ``dqn``) are
built by :func:`social_active_perception.learning.adapters.make_goal_policy`, which knows every name.
"""
from __future__ import annotations

from typing import Any, Dict, Optional

from social_active_perception.evaluation.episode import (
    DeterministicAdapter,
    NearestPointAdapter,
    PerceptionPipeline,
    PolicyAdapter,
    RandomGoalAdapter,
    StaticAdapter,
    legacy_pipeline_name,
)
from social_active_perception.perception.pipeline import PipelineConfig
from social_active_perception.policy import DeterministicPolicy, load_policy_config
from social_active_perception.policy.confirmation import ConfirmationConfig, load_confirmation_config

DETERMINISTIC = "deterministic"
BASELINES = ("static", "random", "nearest", "coverage")
LEARNED_POLICIES = ("learned", "dqn")  # learning/adapters.py


def pipeline_name(opts: Dict[str, Any]) -> str:
    """``opts["pipeline"]`` (config/perception.yaml), else the one the legacy ``detection`` / ``hybrid`` name
    (:func:`.episode.legacy_pipeline_name`)."""
    return opts.get("pipeline") or legacy_pipeline_name(opts["detection"], opts["classifier"], opts.get("hybrid", True))


def make_pipeline(opts: Dict[str, Any]) -> PerceptionPipeline:
    """The run's perception pipeline (perception/pipeline.py, the one the robot runs): :func:`pipeline_name`
    with the run's leg classifier ``opts["classifier"]``, threshold ``opts["conf_thresh"]`` and, when set,
    detector checkpoint ``opts["checkpoint"]`` (relative paths: the working directory, else the package,
    e.g. on a Ray worker whose working directory is elsewhere)."""
    overrides: Dict[str, Any] = {"classifier": opts["classifier"], "conf_thresh": float(opts.get("conf_thresh", 0.35))}
    if opts.get("checkpoint"):
        overrides["detector"] = {"checkpoint": opts["checkpoint"]}
    if PipelineConfig.from_config(pipeline_name(opts), overrides=overrides).detector_kind == "dr_spaam":
        import torch

        torch.set_num_threads(1)
    return PerceptionPipeline.from_config(pipeline_name(opts), overrides=overrides)


def preset_of(policy: str, opts: Dict[str, Any]) -> str:
    """``deterministic@social`` -> ``social``; ``deterministic`` -> ``opts["policy_preset"]``."""
    return policy.split("@", 1)[1] if "@" in policy else opts["policy_preset"]


def tracked_rule(confirmation: Optional[Dict[str, Any]]) -> ConfirmationConfig:
    """The tracked rule from ``opts["confirmation"]`` (a ConfirmationConfig dict; empty / None: config/policy.yaml)."""
    if confirmation:
        return ConfirmationConfig(**dict(confirmation, rule="tracked"))
    return load_confirmation_config(overrides={"rule": "tracked"})


def make_deterministic_policy(preset: str, scenario: str, seed: int,
                              confirmation: Optional[Dict[str, Any]] = None) -> DeterministicPolicy:
    """:class:`DeterministicPolicy` of config/policy.yaml preset ``preset`` in ``scenario``, SCANNING seeded by ``seed``."""
    cfg = load_policy_config(overrides={"preset": preset, "scenario": scenario, "seed": seed})
    return DeterministicPolicy(scenario, cfg, confirmation=tracked_rule(confirmation))


def make_policy(name: str, scenario: str, seed: int, opts: Dict[str, Any]) -> PolicyAdapter:
    """The goal policy ``name`` (module docstring) for one run; ValueError for other names."""
    if name.split("@", 1)[0] == DETERMINISTIC:
        policy = make_deterministic_policy(preset_of(name, opts), scenario, seed, opts.get("confirmation"))
        return DeterministicAdapter(policy, name=name)
    if name == "static":
        return StaticAdapter()
    if name == "random":
        return RandomGoalAdapter(seed=seed)
    if name == "nearest":
        return NearestPointAdapter()
    if name == "coverage":
        from social_active_perception.evaluation.coverage import CoverageAdapter

        return CoverageAdapter()
    if name in LEARNED_POLICIES:
        raise ValueError("policy %r is a learned model: build it with learning.adapters.make_goal_policy" % name)
    raise ValueError("unknown policy %r" % name)
