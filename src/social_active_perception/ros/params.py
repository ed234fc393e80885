"""Reading node parameters once, from private (~) names, and logging the effective configuration.

:class:`ParamReader` reads ``~name`` parameters with defaults and remembers what was used.
``get`` returns the raw value; the typed getters (``get_float``, ``get_int``, ``get_bool``,
``get_str``) also check it against a :class:`~social_active_perception.config_checks.Rule` and raise
``ConfigError`` naming the parameter: ``"~people_rate must be a finite number > 0, got 0"``.
:meth:`ParamReader.load` runs a loader on a parameter's value (a config file, a world, a
checkpoint) and names the parameter in whatever it raises.

:func:`build_node` turns every exception of a node's construction (a bad parameter, a missing or
unreadable file, a YAML error, a checkpoint that does not load) into ONE fatal log line and exit
status 2.
"""
from __future__ import annotations

import traceback
from typing import Any, Callable, Dict, Optional, Sequence, TypeVar

import rospy
import yaml

from social_active_perception.config_checks import BOOL, ConfigError, Rule, error_line, integer, number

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

    def get_checked(self, name: str, default: Any, rule: Rule) -> Any:
        """``get(name, default)`` checked by ``rule`` (the default is checked too)."""
        value = rule.check("~" + name, self.get(name, default))
        self.used[name] = value
        return value

    def get_float(self, name: str, default: Any = REQUIRED, gt: Optional[float] = None, ge: Optional[float] = None,
                  lt: Optional[float] = None, le: Optional[float] = None, allow_none: bool = False) -> float:
        """A finite number within the bounds given (an int is accepted)."""
        return self.get_checked(name, default, number(gt=gt, ge=ge, lt=lt, le=le, allow_none=allow_none))

    def get_int(self, name: str, default: Any = REQUIRED, ge: Optional[float] = None,
                le: Optional[float] = None) -> int:
        """An integer within the bounds given."""
        return self.get_checked(name, default, integer(ge=ge, le=le))

    def get_bool(self, name: str, default: Any = REQUIRED) -> bool:
        """A bool (``true`` / ``false``; not 0 / 1 or a string)."""
        return self.get_checked(name, default, BOOL)

    def get_str(self, name: str, default: Any = REQUIRED, choices: Sequence[str] = (), nonempty: bool = False) -> str:
        """A string, one of ``choices`` when given, not empty with ``nonempty``."""
        return self.get_checked(name, default, Rule("str", choices=tuple(choices), nonempty=nonempty))

    def get_tree(self, name: str) -> Dict[str, Any]:
        """A private namespace (e.g. ``~classifier``) as a dict ({} when absent)."""
        value = rospy.get_param("~" + name, {})
        if not isinstance(value, dict):
            raise ValueError("parameter %s must be a mapping" % rospy.resolve_name("~" + name))
        self.used[name] = value
        return value

    @staticmethod
    def load(name: str, loader: Callable[[Any], T], value: Any) -> T:
        """``loader(value)``; any exception becomes ConfigError ``"~name VALUE: <one line>"`` (a
        ConfigError, which names its own parameter, passes unchanged)."""
        try:
            return loader(value)
        except ConfigError:
            raise
        except Exception as exc:  # a file that is missing, unreadable, not YAML, not a checkpoint...
            line = error_line(exc)
            prefix = "%s: " % value
            if line.startswith(prefix):  # the error names the file already
                line = line[len(prefix):]
            raise ConfigError("~%s %s: %s" % (name, value, line)) from exc

    def log(self, node: str) -> None:
        rospy.loginfo("%s configuration:\n%s", node, yaml.safe_dump(self.used, sort_keys=True).rstrip())


def fatal_line(exc: BaseException) -> str:
    """The one line :func:`build_node` logs for a construction error."""
    return "%s: bad configuration: %s" % (rospy.get_name(), error_line(exc))


def build_node(name: str, factory: Callable[[], T]) -> T:
    """``rospy.init_node(name)`` and ``factory()``; any error of the construction (a bad parameter,
    a missing file, a YAML error, a checkpoint that does not load, ...) is logged as ONE fatal line
    naming it, and the process exits with status 2, like every node here (the traceback of an
    unexpected exception type goes to the debug log)."""
    rospy.init_node(name)
    try:
        return factory()
    except rospy.ROSInterruptException:
        raise
    except Exception as e:  # every start-up failure ends in one line + exit 2
        if not isinstance(e, (ValueError, KeyError, TypeError, OSError, yaml.YAMLError)):
            rospy.logdebug("%s", traceback.format_exc())
        rospy.logfatal(fatal_line(e))
        raise SystemExit(2) from None
