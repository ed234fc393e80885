"""config_checks: the rules every config object, node parameter and CLI option is checked with (issue 16)."""
from __future__ import annotations

import dataclasses
import math

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.config_checks import (
    BOOL,
    ConfigError,
    Rule,
    check_fields,
    check_mapping,
    choice,
    error_line,
    integer,
    number,
)

ANY_VALUE = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                      st.text(max_size=5), st.lists(st.integers(), max_size=2), st.dictionaries(st.text(max_size=2), st.integers(), max_size=1))


def test_number_bounds_and_message():
    rule = number(gt=0, le=1)
    assert rule.check("dt", 0.5) == 0.5 and rule.check("dt", 1) == 1.0
    for bad in (0, -1, 1.5, math.nan, math.inf, "0.5", None, True, [0.5]):
        with pytest.raises(ConfigError) as err:
            rule.check("sim config [simulation] dt", bad)
        assert str(err.value) == "sim config [simulation] dt must be a finite number > 0 and <= 1, got %r" % (bad,)


def test_integer_bool_choice_string():
    assert integer(ge=1).check("n", 3.0) == 3 and isinstance(integer().check("n", 3.0), int)
    for bad in (2.5, True, "3", math.nan, 0):
        with pytest.raises(ConfigError, match="n must be an integer >= 1"):
            integer(ge=1).check("n", bad)
    assert BOOL.check("b", False) is False
    for bad in (0, 1, "true", None):
        with pytest.raises(ConfigError, match="b must be true or false"):
            BOOL.check("b", bad)
    assert choice("a", "b").check("c", "b") == "b"
    with pytest.raises(ConfigError, match="c must be one of a, b, got 'x'"):
        choice("a", "b").check("c", "x")
    with pytest.raises(ConfigError, match="must be a non-empty string"):
        Rule("str", nonempty=True).check("frame", "")
    assert number(allow_none=True).check("x", None) is None
    assert number(allow_inf=True).check("x", math.inf) == math.inf


@settings(max_examples=300, deadline=None)
@given(value=ANY_VALUE, low=st.floats(-5, 5), width=st.floats(0, 5))
def test_property_a_rule_returns_a_value_in_bounds_or_raises_config_error(value, low, width):
    rule = number(ge=low, le=low + width)
    try:
        v = rule.check("p", value)
    except ConfigError as e:  # never another exception type
        assert str(e).startswith("p must be ") and "\n" not in str(e)
    else:
        assert isinstance(v, float) and math.isfinite(v) and low <= v <= low + width


@dataclasses.dataclass
class _Cfg:
    rate: float = 10.0
    beams: int = 4
    on: bool = True
    name: str = "x"
    limit: float = math.inf


def test_check_fields_uses_the_type_of_the_default_and_explicit_rules():
    check_fields(_Cfg(), "cfg")
    with pytest.raises(ConfigError, match=r"cfg rate must be a finite number, got nan"):
        check_fields(_Cfg(rate=math.nan), "cfg")
    with pytest.raises(ConfigError, match="cfg beams must be an integer"):
        check_fields(_Cfg(beams=1.5), "cfg")
    with pytest.raises(ConfigError, match="cfg on must be true or false"):
        check_fields(_Cfg(on="yes"), "cfg")
    check_fields(_Cfg(limit=math.inf), "cfg")  # an inf default allows inf
    with pytest.raises(ConfigError, match="cfg rate must be a finite number > 0"):
        check_fields(_Cfg(rate=0.0), "cfg", {"rate": number(gt=0)})
    check_mapping({"rate": 5, "unknown_key": "left to the caller"}, _Cfg, "cfg")
    with pytest.raises(ConfigError, match="cfg beams"):
        check_mapping({"beams": None}, _Cfg, "cfg")


def test_error_line_is_one_line_naming_the_file():
    try:
        open("/nonexistent/file.yaml")
    except OSError as e:
        assert error_line(e) == "/nonexistent/file.yaml: No such file or directory"
    try:
        yaml.safe_load("a: [\n")
    except yaml.YAMLError as e:
        line = error_line(e)
        assert "not valid YAML" in line and "\n" not in line
    assert error_line(KeyError("required parameter /x/world is not set")) == "required parameter /x/world is not set"
    assert error_line(RuntimeError("a\nb")) == "RuntimeError: a b"
    long = error_line(RuntimeError("x" * 1000))
    assert len(long) <= 300 + len("RuntimeError: ") and long.endswith("...")
