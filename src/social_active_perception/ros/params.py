"""Reading node parameters once, from private (~) names, and logging the effective configuration."""
from __future__ import annotations

from typing import Any, Callable, Dict, TypeVar

import rospy
import yaml

T = TypeVar("T")

REQUIRED = object()
"""Marker default: the parameter has no default and its absence is an error."""


class ParamReader:
    """Reads ``~name`` parameters with defaults and remembers what was used, for the start-up log."""

    def __init__(self) -> None:
        self.used: Dict[str, Any] = {}

    def get(self, name: str, default: Any = REQUIRED) -> Any:
        key = "~" + name
        if default is REQUIRED and not rospy.has_param(key):
            raise KeyError("required parameter %s is not set" % rospy.resolve_name(key))
        value = rospy.get_param(key) if default is REQUIRED else rospy.get_param(key, default)
        self.used[name] = value
        return value

    def get_tree(self, name: str) -> Dict[str, Any]:
        """A private namespace (e.g. ``~classifier``) as a dict ({} when absent)."""
        value = rospy.get_param("~" + name, {})
        if not isinstance(value, dict):
            raise ValueError("parameter %s must be a mapping" % rospy.resolve_name("~" + name))
        self.used[name] = value
        return value

    def log(self, node: str) -> None:
        rospy.loginfo("%s configuration:\n%s", node, yaml.safe_dump(self.used, sort_keys=True).rstrip())


def build_node(name: str, factory: Callable[[], T]) -> T:
    """``rospy.init_node(name)`` and ``factory()``; a bad configuration (KeyError / ValueError /
    TypeError from the parameters) is logged as fatal and exits with status 2, like every node here."""
    rospy.init_node(name)
    try:
        return factory()
    except (KeyError, ValueError, TypeError) as e:
        rospy.logfatal("%s: bad configuration: %s" % (rospy.get_name(), e))
        raise SystemExit(2) from None
