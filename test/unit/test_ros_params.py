"""ros/params.py without a master: typed, bounded getters and build_node's one-line fatal + exit 2."""
from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

rospy = pytest.importorskip("rospy")

from social_active_perception.config_checks import ConfigError  # noqa: E402
from social_active_perception.ros import params as rp  # noqa: E402


@pytest.fixture
def server(monkeypatch):
    """A fake parameter server for the private names of node /n."""
    values = {}
    monkeypatch.setattr(rospy, "has_param", lambda key: key in values)
    monkeypatch.setattr(rospy, "get_param", lambda key, *default: values[key] if key in values else default[0])
    monkeypatch.setattr(rospy, "resolve_name", lambda key: "/n/" + key.lstrip("~"))
    return values


def test_get_keeps_working_and_records_the_values(server):
    server["~a"] = 3
    p = rp.ParamReader()
    assert p.get("a") == 3 and p.get("b", "x") == "x" and p.used == {"a": 3, "b": "x"}
    with pytest.raises(KeyError, match="required parameter /n/c is not set"):
        p.get("c")


def test_typed_getters_check_their_bounds(server):
    p = rp.ParamReader()
    server.update({"~rate": 0, "~neg": -5, "~nan": math.nan, "~s": "abc", "~flag": 1, "~n": 2.5, "~frame": ""})
    for call, text in [
        (lambda: p.get_float("rate", 10.0, gt=0), "~rate must be a finite number > 0, got 0"),
        (lambda: p.get_float("neg", 10.0, gt=0), "~neg must be a finite number > 0, got -5"),
        (lambda: p.get_float("nan", 1.0), "~nan must be a finite number, got nan"),
        (lambda: p.get_float("s", 1.0), "~s must be a finite number, got 'abc'"),
        (lambda: p.get_bool("flag", False), "~flag must be true or false, got 1"),
        (lambda: p.get_int("n", 1), "~n must be an integer, got 2.5"),
        (lambda: p.get_str("frame", "map", nonempty=True), "~frame must be a non-empty string, got ''"),
        (lambda: p.get_str("s", "a", choices=("a", "b")), "~s must be one of a, b, got 'abc'"),
    ]:
        with pytest.raises(ConfigError) as err:
            call()
        assert str(err.value) == text
    assert p.get_float("missing", 2, gt=0) == 2.0 and p.used["missing"] == 2.0
    assert p.get_int("other", 3.0, ge=0) == 3


def test_load_names_the_parameter():
    with pytest.raises(ConfigError, match=r"^~config /x\.yaml: No such file or directory$"):
        rp.ParamReader.load("config", lambda path: open(path), "/x.yaml")
    with pytest.raises(ConfigError, match="^~checkpoint c.pt: RuntimeError: bad zip$"):
        rp.ParamReader.load("checkpoint", lambda _: (_ for _ in ()).throw(RuntimeError("bad\nzip")), "c.pt")


@pytest.mark.parametrize("exc", [KeyError("required parameter /n/world is not set"), ValueError("~x must be > 0"),
                                 FileNotFoundError(2, "No such file or directory", "/a.yaml"), RuntimeError("odd")])
def test_build_node_turns_every_start_up_error_into_one_fatal_line_and_exit_2(monkeypatch, exc):
    lines = []
    monkeypatch.setattr(rospy, "init_node", lambda name: None)
    monkeypatch.setattr(rospy, "get_name", lambda: "/n")
    monkeypatch.setattr(rospy, "logfatal", lines.append)
    monkeypatch.setattr(rospy, "logdebug", lambda *a: None)

    def factory():
        raise exc

    with pytest.raises(SystemExit) as err:
        rp.build_node("n", factory)
    assert err.value.code == 2 and len(lines) == 1 and "\n" not in lines[0]
    assert lines[0].startswith("/n: bad configuration: ")
    assert {"KeyError": "/n/world", "ValueError": "~x", "FileNotFoundError": "/a.yaml",
            "RuntimeError": "RuntimeError: odd"}[type(exc).__name__] in lines[0]


VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=4), st.lists(st.integers(), max_size=2))


@given(value=VALUES, low=st.floats(-5, 5), width=st.floats(0, 5))
def test_property_typed_getters_return_a_value_in_bounds_or_one_line_naming_the_parameter(value, low, width):
    """Whatever is on the parameter server: get_float / get_int return a number within the bounds
    (recorded in ``used``) or raise ConfigError, one line starting with the parameter's name."""
    values = {"~p": value}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rospy, "has_param", lambda key: key in values)
        mp.setattr(rospy, "get_param", lambda key, *default: values[key] if key in values else default[0])
        mp.setattr(rospy, "resolve_name", lambda key: "/n/" + key.lstrip("~"))
        for get, kind in ((lambda p: p.get_float("p", 1.0, ge=low, le=low + width), float),
                          (lambda p: p.get_int("p", 1, ge=low, le=low + width), int)):
            reader = rp.ParamReader()
            try:
                v = get(reader)
            except ConfigError as e:
                assert str(e).startswith("~p must be ") and "\n" not in str(e)
            else:
                assert type(v) is kind and math.isfinite(v) and low <= v <= low + width
                assert reader.used["p"] == v
