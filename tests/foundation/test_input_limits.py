"""No file can take a process down or hold it: every malformed, oversized or hostile document is a
ConfigError naming the file or the field, every echo of a bad value is short, and the resource
limits are refused before any work."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from lander_core import files
from lander_core.problem import (
    MAX_NODES,
    MAX_NODES_PER_SECOND,
    MAX_TIME_OF_FLIGHT_S,
    Discretisation,
    ProblemError,
)
from lander_core.profile import load_profile
from lander_core.scenario import load_scenario, load_wind, scenario_from_dict
from lander_core.validate import MAX_ECHO_CHARS, ConfigError, shown

pytestmark = pytest.mark.pure

SCENARIO = files.CONFIG_DIR / "scenarios" / "table2-1.yaml"
PROBLEM = files.CONFIG_DIR / "problems" / "table2-1.yaml"
PROFILE = files.CONFIG_DIR / "profiles" / "gfoldlander.yaml"
LOADERS = {"scenario": load_scenario, "profile": load_profile, "wind": load_wind}


def _doc(path) -> dict:
    return yaml.safe_load(path.read_text())


def _write(tmp_path, data, name="case.yaml"):
    path = tmp_path / name
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _alias_bomb(key: str, levels: int = 9, width: int = 9) -> str:
    """``key: [&a0 [x, ...], &a1 [*a0, ...], ...]``: a few hundred bytes that stand for
    ``width ** levels`` strings once the aliases are followed."""
    anchors = ["&a0 [" + ", ".join(["x"] * width) + "]"]
    anchors += [f"&a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return f"{key}: [" + ", ".join(anchors) + "]\n"


# --- files that are not what a loader can read -----------------------------------------------


@pytest.mark.parametrize("kind", sorted(LOADERS))
@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"name: x\n\xff\xfe\x00: 1\n", r"not UTF-8 text \(byte 0xff at offset 8\)"),
        (b"[1, 2, 3]\n", "expected a mapping at the top level"),
        (b"", "expected a mapping at the top level"),
        (b"a: [1, 2\n", "not valid YAML"),
        (b"a: !!python/object:os.system ls\n", "not valid YAML"),
        (b"a: " + b"[" * 200 + b"]" * 200 + b"\n", "nested deeper than 32 levels"),
        (b"a: &r [*r]\n", "recursive alias"),
        (b"a: " + b"9" * 5000 + b"\n", "not valid YAML"),
    ],
    ids=["non-utf8", "list", "empty", "broken", "python-tag", "deep", "recursive", "huge-int"],
)
def test_a_file_no_loader_can_read_is_a_config_error_naming_it(tmp_path, kind, content, needle):
    path = _write(tmp_path, content)
    with pytest.raises(ConfigError, match=needle) as info:
        LOADERS[kind](path)
    assert str(path) in str(info.value)


def test_a_file_over_the_size_limit_is_refused_before_it_is_parsed(tmp_path):
    text = SCENARIO.read_text() + "# " + "x" * files.MAX_FILE_BYTES + "\n"
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=f"larger than the limit of {files.MAX_FILE_BYTES}"):
        load_scenario(path)
    # just under the limit, the same file loads (a comment is nothing)
    path.write_text(SCENARIO.read_text() + "# " + "x" * (files.MAX_FILE_BYTES - 2000) + "\n")
    assert load_scenario(path).name == "table2-1"


@pytest.mark.parametrize("key", ["name", "description", "wind", "profile"])
def test_an_alias_bomb_is_refused_with_a_short_message(tmp_path, key):
    data = SCENARIO.read_text().replace("name: table2-1\n", "").replace("wind: wind1\n", "")
    data = "\n".join(line for line in data.splitlines() if not line.startswith("description"))
    text = data + "\n" + _alias_bomb(key)
    assert len(_alias_bomb(key)) < 700
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match="more than 100000 values with its aliases expanded") as e:
        load_scenario(path)
    assert len(str(e.value)) < len(str(path)) + 100


def test_aliases_within_the_limit_still_work(tmp_path):
    doc = SCENARIO.read_text()
    doc = doc.replace(
        "initial: {position_m: [40.0, 40.0, 60.0], velocity_m_s: [0.0, 0.0, 0.0]}",
        "initial: {position_m: [40.0, 40.0, 60.0], velocity_m_s: &rest [0.0, 0.0, 0.0]}",
    )
    doc = doc.replace("velocity_m_s: [0.0, 0.0, 0.0]}", "velocity_m_s: *rest}")
    assert "*rest" in doc
    assert load_scenario(_write(tmp_path, doc)).target_vel_m_s.tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "name",
    ["bad\0name", "x" * (files.MAX_NAME_CHARS + 1), "/" + "y" * 300 + "/z", ""],
    ids=["nul", "too-long", "long-component", "empty"],
)
def test_a_name_the_file_system_refuses_is_a_config_error(name):
    with pytest.raises(ConfigError, match="profile"):
        load_profile(name)


def test_a_folder_or_a_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="unknown scenario"):
        load_scenario(tmp_path)
    with pytest.raises(ConfigError, match="scenario file not found"):
        load_scenario(tmp_path / "missing.yaml")


def test_keys_that_are_not_strings_are_named(tmp_path):
    path = _write(tmp_path, SCENARIO.read_text() + "7: 3\n? [1, 2]\n: 4\n")
    with pytest.raises(ConfigError):  # a list key is not valid YAML for a mapping
        load_scenario(path)
    path = _write(tmp_path, SCENARIO.read_text() + "7: 3\n2.5: x\n")
    with pytest.raises(ConfigError, match=r"unknown key\(s\) 2.5, 7"):
        load_scenario(path)


# --- numbers as users write them -------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "value"),
    [("1e9", 1e9), ("1.0e9", 1e9), ("2E-3", 2e-3), (".5e2", 50.0), ("-1.5e+1", -15.0)],
)
def test_exponent_floats_are_numbers(text, value):
    assert files.parse_yaml(f"a: {text}") == {"a": value}


@pytest.mark.parametrize(("text", "value"), [("12", 12), ("1_000", 1000), ("e9", "e9")])
def test_other_scalars_keep_their_yaml_meaning(text, value):
    assert files.parse_yaml(f"a: {text}") == {"a": value}


def test_a_rate_written_1e9_is_refused_as_the_number_it_is(tmp_path):
    text = SCENARIO.read_text().replace("nodes_per_second: 15", "nodes_per_second: 1e9")
    with pytest.raises(
        ConfigError,
        match=r"discretisation\.nodes_per_second: must be in \(0, 100\], got 1000000000\.0",
    ):
        load_scenario(_write(tmp_path, text))
    text = SCENARIO.read_text().replace("nodes_per_second: 15", "nodes_per_second: 1.5e1")
    assert load_scenario(_write(tmp_path, text)).discretisation.nodes_per_second == 15.0


# --- echoes of bad values stay short ---------------------------------------------------------


def _shared_bomb(levels: int = 9, width: int = 9) -> list:
    """The data an alias bomb stands for: width ** levels items, built from shared lists."""
    value: list = ["x"] * width
    for _ in range(levels - 1):
        value = [value] * width
    return value


@pytest.mark.parametrize(
    "value",
    [
        _shared_bomb(),
        "s" * 10_000_000,
        b"\xff" * 10_000_000,
        10**5000,
        -(10**5000),
        {f"k{i}": list(range(1000)) for i in range(1000)},
        np.zeros(10**6),
    ],
    ids=["bomb", "string", "bytes", "huge-int", "huge-negative", "mapping", "array"],
)
def test_shown_is_short_whatever_the_value(value):
    text = shown(value)
    assert 0 < len(text) <= MAX_ECHO_CHARS


def test_shown_keeps_short_values_as_repr():
    for value in ([40.0, 40.0], "wind9", {"a": 1}, 3, -2.5, None, b"ab"):
        assert shown(value) == repr(value)


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("initial", "position_m"), _shared_bomb()),
        (("episode",), _shared_bomb()),
        (("name",), _shared_bomb()),
        (("wind",), _shared_bomb()),
        (("constraints", "max_speed_m_s"), "z" * 100_000),
        (("episode", "timeout_s"), 10**400),
        (("initial", "position_m"), [10**400, 0, 0]),
        (("initial", "position_m"), [True, 0.0, 0.0]),
        (("initial", "position_m"), list(range(10**5))),
    ],
    ids=[
        "bomb-vector",
        "bomb-section",
        "bomb-name",
        "bomb-wind",
        "long-string",
        "huge-int",
        "huge-int-item",
        "bool-item",
        "long-list",
    ],
)
def test_a_huge_bad_value_gives_a_short_message_naming_its_field(path, value):
    data = yaml.safe_load(SCENARIO.read_text())
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data)
    message = str(info.value)
    assert len(message) < 300, message[:400]
    if path != ("name",):
        assert ".".join(path) in message


def test_a_section_given_as_an_empty_list_is_refused():
    data = yaml.safe_load(SCENARIO.read_text())
    data["episode"] = []
    with pytest.raises(ConfigError, match=r"episode: expected a mapping, got \[\]"):
        scenario_from_dict(data)
    data["episode"] = None  # null: the section's defaults
    assert scenario_from_dict(data).episode.timeout_s == 60.0


# --- resource limits -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (("discretisation", "nodes_per_second"), 1.0e9, "nodes_per_second: must be in"),
        (("discretisation", "nodes_per_second"), MAX_NODES_PER_SECOND + 1, "nodes_per_second"),
        (("discretisation",), {"n_nodes": MAX_NODES + 1}, "n_nodes: must be an integer in"),
        (("time_of_flight_s",), 1.0e7, r"time_of_flight_s: must be in \(0, 600\]"),
        (("time_of_flight_s",), MAX_TIME_OF_FLIGHT_S + 1, "time_of_flight_s"),
        (("episode", "timeout_s"), 1.0e9, r"episode\.timeout_s: must be <= 3600"),
    ],
)
def test_resource_limits_are_refused_when_the_file_is_read(path, value, needle):
    data = yaml.safe_load(SCENARIO.read_text())
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(ConfigError, match=needle):
        scenario_from_dict(data)


def test_a_fixed_time_of_flight_beyond_the_node_limit_is_refused_naming_the_rate():
    problem = load_scenario(PROBLEM).guidance_problem(None)
    ok = replace(problem, time_of_flight_s=9.0, discretisation=Discretisation(100.0))
    assert ok.validate() == []  # 901 nodes
    too_many = replace(ok, time_of_flight_s=10.0)  # 1001 nodes
    (error,) = too_many.validate()
    assert error.startswith("discretisation.nodes_per_second:") and str(MAX_NODES) in error
    with pytest.raises(ProblemError, match="discretisation.nodes_per_second"):
        too_many.discretisation.nodes_for(10.0)
    with pytest.raises(ProblemError, match="discretisation.nodes_per_second"):
        too_many.discretisation.nodes_for(math.nan)


def test_a_huge_mesh_is_refused():
    data = yaml.safe_load(PROFILE.read_text())
    data["body"]["mesh_rings"] = 100_000
    from lander_core.profile import profile_from_dict

    with pytest.raises(ConfigError, match=r"body\.mesh_rings: must be <= 256"):
        profile_from_dict(data)


def test_profile_sections_refuse_unknown_keys():
    from lander_core.profile import profile_from_dict

    for section, key in (("body", "lenght_m"), ("legs", "mass"), ("guidance", "lambda")):
        data = yaml.safe_load(PROFILE.read_text())
        data[section][key] = 1.0
        with pytest.raises(ConfigError, match=rf"{section}: unknown key\(s\) {key}"):
            profile_from_dict(data)


# --- physically impossible inputs ------------------------------------------------------------


@pytest.mark.parametrize(
    "gravity",
    [[0.0, 0.0, 9.81], [9.81, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1e3, 1e-9]],
    ids=["up", "sideways", "none", "almost-horizontal-up"],
)
def test_gravity_that_does_not_point_down_is_refused_everywhere(tmp_path, gravity):
    problem_file = _doc(PROBLEM)
    problem_file["gravity_m_s2"] = gravity
    with pytest.raises(ConfigError, match=r"gravity_m_s2: must point down"):
        load_scenario(_write(tmp_path, problem_file))
    profile = _doc(PROFILE)
    profile["gravity_m_s2"] = gravity
    with pytest.raises(ConfigError, match=r"gravity_m_s2: must point down"):
        load_profile(_write(tmp_path, profile, "profile.yaml"))
    problem = replace(load_scenario(PROBLEM).guidance_problem(None), gravity_m_s2=gravity)
    assert problem.validate()[0].startswith("gravity_m_s2: must point down")


def test_gravity_of_another_size_pointing_down_is_accepted():
    problem = load_scenario(PROBLEM).guidance_problem(None)
    assert replace(problem, gravity_m_s2=[0.0, 0.0, -1.62]).validate() == []  # the Moon


def test_tilted_gravity_is_planned_for_but_not_simulated(tmp_path):
    tilted = [0.0, 1.7, -9.66]  # 10 degrees from -Z: the guidance's cone follows -g
    assert (
        replace(load_scenario(PROBLEM).guidance_problem(None), gravity_m_s2=tilted).validate() == []
    )
    profile = _doc(PROFILE)
    profile["gravity_m_s2"] = tilted
    with pytest.raises(ConfigError, match=r"gravity_m_s2: must point along -Z"):
        load_profile(_write(tmp_path, profile, "profile.yaml"))


def test_a_document_copied_is_not_changed_by_loading(tmp_path):
    data = yaml.safe_load(SCENARIO.read_text())
    before = copy.deepcopy(data)
    scenario_from_dict(data)
    assert data == before
