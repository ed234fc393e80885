"""Fuzz set over the core configuration objects (issue 16: bad configurations ended in tracebacks or
were accepted silently). For every key of the simulator (SimConfig sections, LaserConfig), the
detector (config/detector.yaml, CutoutConfig), the leg classifier (ClassifierParams), the navigation
(PlannerConfig, FollowerConfig, VelocityLimits) and the footprint config, the bad values derived
from the key's rule (wrong types, NaN, inf, each side of its bounds) must raise a ValueError / KeyError
whose ONE line names the key; the shipped defaults and the bound values themselves are accepted."""
from __future__ import annotations

import dataclasses
import math

import pytest
import yaml

from social_active_perception.config_checks import Rule, _field_rules
from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.navigation import follower as fl
from social_active_perception.navigation.planner import PLANNER_RULES, PlannerConfig
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.dr_spaam.cutouts import CUTOUT_RULES, CutoutConfig
from social_active_perception.perception.dr_spaam.detector import DETECTOR_RULES, Detector
from social_active_perception.perception.footprint import FootprintConfig
from social_active_perception.sim import config_rules
from social_active_perception.sim.simulator import SimConfig, load_sim_config, sim_config_from_dict


def bad_values(rule: Rule):
    """Values ``rule`` must reject: wrong types, NaN / inf, just outside each bound."""
    wrong_type = [[1.0], {"a": 1}]
    if rule.kind == "bool":
        return wrong_type + [1, 0, "true", None]
    if rule.kind == "str":
        out = wrong_type + [5] + ([] if rule.allow_none else [None])
        return out + ([""] if rule.nonempty else []) + (["no_such_choice"] if rule.choices else [])
    out = wrong_type + ["1.0", True, math.nan] + ([] if rule.allow_none else [None])
    if not rule.allow_inf:
        out += [math.inf, -math.inf]
    if rule.kind == "int":
        out.append(1.5)
    for bound, delta in ((rule.gt, 0.0), (rule.ge, -1.0), (rule.lt, 0.0), (rule.le, 1.0)):
        if bound is not None:
            out.append(bound + delta)
    return out


def good_values(rule: Rule):
    """Values ``rule`` accepts: its inclusive bounds."""
    return [v for v in (rule.ge, rule.le) if v is not None and rule.kind in ("number", "int")]


def cases(rules_by_section, classes):
    for section, cls in classes.items():
        for key, rule in _field_rules(cls, rules_by_section.get(section)).items():
            for value in bad_values(rule):
                yield section, key, value


def _expect_named_error(key, fn, *args, **kwargs):
    with pytest.raises((ValueError, KeyError)) as err:
        fn(*args, **kwargs)
    text = str(err.value)
    assert key in text and "\n" not in text, text


SIM_CLASSES = config_rules._section_classes()


@pytest.mark.parametrize("section,key,value", list(cases(config_rules.RULES, SIM_CLASSES)),
                         ids=lambda v: repr(v)[:20])
def test_sim_sections_reject_every_bad_value(section, key, value):
    _expect_named_error("[%s] %s" % (section, key), sim_config_from_dict, {section: {key: value}})


@pytest.mark.parametrize("key", sorted(config_rules.TOP_LEVEL))
def test_sim_simulation_section(key):
    for value in bad_values(config_rules.TOP_LEVEL[key]):
        _expect_named_error("[simulation] %s" % key, sim_config_from_dict, {"simulation": {key: value}})
    with pytest.raises(ValueError, match="dt must be a finite number > 0"):
        SimConfig(dt=0.0)  # a direct construction is checked too (issue: sim `dt: 0`)


def test_sim_yaml_files_name_the_file_and_the_key(tmp_path):
    assert load_sim_config() == SimConfig()
    cfg = load_yaml(package_path("config", "sim.yaml"))
    for section, key, value in [("simulation", "dt", 0), ("laser", "n_beams", 10**7), ("robot", "a_max", -1.0),
                                ("social_force", "speed_min", ".nan")]:
        bad = dict(cfg, **{section: dict(cfg[section], **{key: value})})
        path = tmp_path / ("%s_%s.yaml" % (section, key))
        text = yaml.safe_dump(bad).replace("'.nan'", ".nan")
        path.write_text(text)
        _expect_named_error("%s: sim config [%s] %s" % (path, section, key), load_sim_config, str(path))
    with pytest.raises(ValueError, match=r"needs speed_min <= speed_max"):
        sim_config_from_dict({"social_force": {"speed_min": 2.0, "speed_max": 1.0}})


def test_sim_rule_bounds_are_accepted():
    for section, cls in SIM_CLASSES.items():
        for key, rule in _field_rules(cls, config_rules.RULES.get(section)).items():
            for value in good_values(rule):
                if section == "laser" and key in ("angle_min", "angle_max", "range_min", "range_max"):
                    continue  # checked against each other by LaserConfig
                sim_config_from_dict({section: {key: value}})


LC_CLASSES = {"template": lc.TemplateParams, "grouping": lc.GroupingParams, "smoothing": lc.SmoothingParams}


@pytest.mark.parametrize("section,key,value", list(cases(lc.RULES, LC_CLASSES)), ids=lambda v: repr(v)[:20])
def test_leg_classifier_rejects_every_bad_value(section, key, value):
    _expect_named_error(key, lc.ClassifierParams.from_dict, {section: {key: value}})


def test_leg_classifier_other_bad_shapes():
    for d, key in (({"preset": "nope"}, "preset"), ({"circle_fit": "ransac"}, "circle_fit"),
                   ({"template": "abc"}, "template"), ({"grouping": {"nope": 1}}, "nope"), ({"nope": 1}, "nope")):
        _expect_named_error(key, lc.ClassifierParams.from_dict, d)
    assert lc.ClassifierParams.from_dict({"smoothing": {"max_half_window": lc.MAX_HALF_WINDOW}})


NAV = {"planner": (PlannerConfig, PLANNER_RULES), "controller": (fl.FollowerConfig, fl.CONTROLLER_RULES),
       "limits": (fl.VelocityLimits, {})}


@pytest.mark.parametrize("section,key,value",
                         list(cases({k: r for k, (_, r) in NAV.items()}, {k: c for k, (c, _) in NAV.items()})),
                         ids=lambda v: repr(v)[:20])
def test_navigation_rejects_every_bad_value(section, key, value):
    cls = NAV[section][0]
    _expect_named_error(key, cls.from_dict, {key: value})


def test_navigation_ranges_and_unknown_keys():
    for cls, _ in NAV.values():
        _expect_named_error("nope", cls.from_dict, {"nope": 1})
    for key in ("robot_radius", "cost_distance", "replan_after"):
        _expect_named_error(key, PlannerConfig.from_dict, {key: -1.0})
    _expect_named_error("scan_median_window", fl.FollowerConfig.from_dict, {"scan_median_window": 4})
    _expect_named_error("scan_median_window", fl.FollowerConfig.from_dict,
                        {"scan_median_window": fl.MAX_MEDIAN_WINDOW + 2})
    _expect_named_error("v_max", fl.VelocityLimits.from_dict, {"v_max": -1.0})


@pytest.mark.parametrize("key", sorted(DETECTOR_RULES))
def test_detector_config_rejects_every_bad_value(key):
    cfg = load_yaml(package_path("config", "detector.yaml"))
    for value in bad_values(DETECTOR_RULES[key]):
        bad = dict(cfg, checkpoint="")
        bad[key] = value
        _expect_named_error("detector config %s" % key, Detector.from_config, bad)


def test_detector_config_sections_and_constructor():
    cfg = load_yaml(package_path("config", "detector.yaml"))
    for key, value in (("network", "abc"), ("cutout", [1])):
        _expect_named_error(key, Detector.from_config, dict(cfg, checkpoint="", **{key: value}))
    for key, value in (("nms_radius", -1.0), ("min_confidence", 2.0), ("max_beams", 0), ("max_window_samples", 10)):
        _expect_named_error(key, Detector, **{key: value})  # issue: `_nms_radius:=-1` was accepted
    for key, rule in CUTOUT_RULES.items():
        for value in bad_values(rule):
            _expect_named_error("cutout %s" % key, CutoutConfig.from_dict, {key: value})


def test_footprint_config():
    FootprintConfig()
    for key, value in (("max_extent", 1.5), ("max_beams", 0), ("radius", math.nan), ("min_points", 2.5)):
        _expect_named_error(key, dataclasses.replace, FootprintConfig(), **{key: value})
