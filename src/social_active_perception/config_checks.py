"""Range checks of configuration values, shared by the core's config objects, the nodes and the CLIs.

A bad value raises :class:`ConfigError` (a ValueError) with ONE line naming the parameter, the
rule and the value: ``"sim config [simulation] dt must be a finite number > 0, got 0"``. The
callers (``ros.params.build_node``, the offline commands) print that line and exit with status 2.

:class:`Rule` describes one value (kind + bounds); :func:`check_fields` checks every field of a
dataclass instance and :func:`check_mapping` every key of a raw mapping (a YAML section, before the
dataclass is built), each with explicit rules where a field has a range and, for the others, a rule
from the type of the field's default (float: a finite number, int: an integer, bool: a bool, str:
a string). :func:`error_line` turns any exception (missing file, YAML syntax, checkpoint load) into
one line.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, Mapping, Optional, Sequence

import numpy as np


class ConfigError(ValueError):
    """A configuration value or file that cannot be used; the message is one line naming it."""


def _bound_text(gt: Optional[float], ge: Optional[float], lt: Optional[float], le: Optional[float]) -> str:
    parts = []
    for op, v in ((">", gt), (">=", ge), ("<", lt), ("<=", le)):
        if v is not None:
            parts.append("%s %g" % (op, v))
    return " and ".join(parts)


@dataclasses.dataclass(frozen=True)
class Rule:
    """What a value must be: ``kind`` number | int | bool | str, with optional bounds / choices.

    ``allow_inf`` (numbers): +-inf passes (NaN never does). ``allow_none``: None passes (an optional
    value). ``choices`` (str): the allowed strings.
    """

    kind: str = "number"
    gt: Optional[float] = None
    ge: Optional[float] = None
    lt: Optional[float] = None
    le: Optional[float] = None
    allow_inf: bool = False
    allow_none: bool = False
    choices: Sequence[str] = ()
    nonempty: bool = False

    def describe(self) -> str:
        bounds = _bound_text(self.gt, self.ge, self.lt, self.le)
        if self.kind == "number":
            text = "a number" if self.allow_inf else "a finite number"
        elif self.kind == "int":
            text = "an integer"
        elif self.kind == "bool":
            text = "true or false"
        elif self.choices:
            text = "one of %s" % ", ".join(self.choices)
        else:
            text = "a non-empty string" if self.nonempty else "a string"
        text = text + (" " + bounds if bounds else "")
        return text + (" (or null)" if self.allow_none else "")

    def check(self, name: str, value: Any) -> Any:
        """``value`` converted (float / int / bool / str); ConfigError naming ``name`` otherwise."""
        if value is None and self.allow_none:
            return None
        bad = ConfigError("%s must be %s, got %r" % (name, self.describe(), value))
        if self.kind == "bool":
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            raise bad
        if self.kind == "str":
            if not isinstance(value, str) or (self.nonempty and not value) or (self.choices and value not in self.choices):
                raise bad
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise bad
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not (self.allow_inf and self.kind == "number")):
            raise bad
        if self.kind == "int":
            if not v.is_integer():
                raise bad
            v = int(v)
        if ((self.gt is not None and not v > self.gt) or (self.ge is not None and not v >= self.ge)
                or (self.lt is not None and not v < self.lt) or (self.le is not None and not v <= self.le)):
            raise bad
        return v


def number(gt: Optional[float] = None, ge: Optional[float] = None, lt: Optional[float] = None,
           le: Optional[float] = None, allow_inf: bool = False, allow_none: bool = False) -> Rule:
    """A finite number (``allow_inf``: or +-inf) within the bounds given."""
    return Rule("number", gt, ge, lt, le, allow_inf, allow_none)


def integer(ge: Optional[float] = None, le: Optional[float] = None, allow_none: bool = False) -> Rule:
    """An integer (an integral float is accepted) within the bounds given."""
    return Rule("int", ge=ge, le=le, allow_none=allow_none)


def choice(*choices: str) -> Rule:
    """One of the strings ``choices``."""
    return Rule("str", choices=tuple(choices))


BOOL = Rule("bool")
STRING = Rule("str")
NAME = Rule("str", nonempty=True)
FINITE = number()
POSITIVE = number(gt=0)
NON_NEGATIVE = number(ge=0)
PROBABILITY = number(ge=0, le=1)


def check_value(name: str, value: Any, rule: Rule) -> Any:
    """``rule.check(name, value)``."""
    return rule.check(name, value)


def rule_for_default(default: Any) -> Optional[Rule]:
    """The rule implied by a field's default value (None: no rule, e.g. a nested config)."""
    if isinstance(default, bool):
        return BOOL
    if isinstance(default, numbers.Integral):
        return integer()
    if isinstance(default, numbers.Real):
        return FINITE if math.isfinite(float(default)) else number(allow_inf=True)
    if isinstance(default, str):
        return STRING
    return None


def _field_rules(cls: Any, rules: Optional[Mapping[str, Rule]]) -> dict:
    out = {}
    for f in dataclasses.fields(cls):
        rule = (rules or {}).get(f.name)
        if rule is None and f.default is not dataclasses.MISSING:
            rule = rule_for_default(f.default)
        if rule is not None:
            out[f.name] = rule
    return out


def check_fields(obj: Any, where: str, rules: Optional[Mapping[str, Rule]] = None) -> None:
    """Check every field of the dataclass instance ``obj`` (see the module docstring); ``where``
    prefixes the field name in the message (e.g. ``"sim config [robot]"``)."""
    for name, rule in _field_rules(type(obj), rules).items():
        rule.check("%s %s" % (where, name) if where else name, getattr(obj, name))


def check_mapping(data: Optional[Mapping[str, Any]], cls: Any, where: str,
                  rules: Optional[Mapping[str, Rule]] = None) -> None:
    """Check the keys of a raw mapping that are fields of dataclass ``cls`` (unknown keys are left to
    the caller, which names them)."""
    field_rules = _field_rules(cls, rules)
    for key, value in dict(data or {}).items():
        rule = field_rules.get(key)
        if rule is not None:
            rule.check("%s %s" % (where, key) if where else key, value)


def error_line(exc: BaseException, max_chars: int = 300) -> str:
    """One line describing ``exc``: the file and reason of an OSError, the file, line and problem of
    a YAML error, else ``str(exc)`` with its whitespace collapsed (prefixed with the exception type
    unless it is a ValueError / KeyError / ConfigError, whose messages are written to be read), cut
    to ``max_chars`` (torch's unpickling errors run to a paragraph)."""
    if isinstance(exc, OSError) and getattr(exc, "filename", None):
        return "%s: %s" % (exc.filename, exc.strerror or exc)
    mark = getattr(exc, "problem_mark", None)
    if mark is not None:
        return "%s:%d:%d: not valid YAML: %s" % (mark.name, mark.line + 1, mark.column + 1,
                                                getattr(exc, "problem", None) or exc)
    text = " ".join(str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc).split())
    if len(text) > max_chars:
        text = text[:max_chars - 3].rstrip() + "..."
    if isinstance(exc, (ValueError, KeyError)):
        return text or type(exc).__name__
    return "%s: %s" % (type(exc).__name__, text) if text else type(exc).__name__
