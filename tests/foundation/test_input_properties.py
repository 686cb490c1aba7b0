"""Property-based: random scenario, profile and wind documents at every loader.

Documents are a shipped file with random changes (a value replaced by one of another type, a
huge or non-finite number, binary, a deep or empty structure; a key removed; an unknown or nested
key added), or random YAML and random bytes. Every one must load or raise ConfigError; no other
exception, no hang (a guard stops an example after :data:`HANG_GUARD_S`), a message of bounded
length, and a rejection names the field changed (or the file, for a file no parser reads).
Examples are derandomized and bounded so the run is the same every time and stays short.
"""

from __future__ import annotations

import contextlib
import math
import signal
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lander_core import files
from lander_core.profile import load_profile, profile_from_dict
from lander_core.scenario import load_scenario, load_wind, scenario_from_dict, wind_from_dict
from lander_core.validate import ConfigError

pytestmark = pytest.mark.pure

#: An example that takes longer than this is a hang (the loaders take milliseconds).
HANG_GUARD_S = 20.0
#: Longest message a rejection may have (a path of the temporary folder included).
MAX_MESSAGE_CHARS = 700

SETTINGS = settings(
    derandomize=True,
    max_examples=100,
    deadline=None,  # the hang guard bounds an example; the machine's load does not fail it
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    database=None,
)

BASES = {
    "scenario": yaml.safe_load((files.CONFIG_DIR / "scenarios" / "table2-6.yaml").read_text()),
    "problem": yaml.safe_load((files.CONFIG_DIR / "problems" / "table2-1.yaml").read_text()),
    "profile": yaml.safe_load((files.CONFIG_DIR / "profiles" / "gfoldlander.yaml").read_text()),
    "wind": yaml.safe_load((files.CONFIG_DIR / "winds" / "wind3.yaml").read_text()),
}
FROM_DICT = {
    "scenario": scenario_from_dict,
    "problem": scenario_from_dict,
    "profile": profile_from_dict,
    "wind": wind_from_dict,
}
FROM_FILE = {
    "scenario": load_scenario,
    "problem": load_scenario,
    "profile": load_profile,
    "wind": load_wind,
}


class Hang(Exception):
    pass


@contextlib.contextmanager
def hang_guard(seconds: float = HANG_GUARD_S):
    def stop(signum, frame):
        raise Hang(f"no answer within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


# --- random values -------------------------------------------------------------------------

NUMBERS = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -1, 10**400, -(10**400), 2**63, 2**64 + 1]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0]),
)
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    NUMBERS,
    st.text(max_size=30),
    st.binary(max_size=30),
    st.sampled_from(["", "1e9", "wind1", "paper", "constant", "log", "troposphere"]),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5),
        st.dictionaries(st.one_of(st.text(max_size=12), st.integers()), inner, max_size=4),
    ),
    max_leaves=12,
)
DEEP = st.integers(min_value=1, max_value=60).map(lambda n: _nest(n))


def _nest(levels: int):
    value: object = 1.0
    for i in range(levels):
        value = [value] if i % 2 else {"k": value}
    return value


def _paths(data, prefix=()):
    """Every path to a value of a document (mapping keys and list indices)."""
    yield prefix
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from _paths(value, (*prefix, i))


@st.composite
def mutated(draw, kind: str):
    """A copy of the shipped document of ``kind`` with one to three random changes, and the
    string keys along the paths changed."""
    import copy

    data = copy.deepcopy(BASES[kind])
    touched: set[str] = set()
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        paths = [p for p in _paths(data) if p]
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "replace", "deep", "remove", "add"]))
        touched.update(k for k in path if isinstance(k, str))
        if action == "replace":
            parent[path[-1]] = draw(VALUES)
        elif action == "deep":
            parent[path[-1]] = draw(DEEP)
        elif action == "remove" and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == "remove":
            parent.pop(path[-1])
        else:
            target = parent if isinstance(parent, dict) else data
            key = draw(st.one_of(st.text(min_size=1, max_size=12), st.integers()))
            target[key] = draw(VALUES)
            touched.add(str(key))
    return data, touched


def _check_rejection(exc: ConfigError, touched: set[str], where: str = "") -> None:
    message = str(exc)
    assert message, "an empty error message"
    assert len(message) <= MAX_MESSAGE_CHARS, message[:MAX_MESSAGE_CHARS]
    names = {t for t in touched if t} | ({where} if where else set())
    assert any(name in message for name in names) or "unknown key" in message, (
        f"{message!r} names none of {sorted(names)}"
    )


# --- the properties ------------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(BASES))
def test_random_changes_to_a_document_load_or_name_the_field(kind):
    @SETTINGS
    @given(mutated(kind))
    def check(case):
        data, touched = case
        with hang_guard():
            try:
                FROM_DICT[kind](data)
            except ConfigError as exc:
                _check_rejection(exc, touched)

    check()


@pytest.mark.parametrize("kind", sorted(BASES))
def test_random_changes_written_as_yaml_load_or_name_the_field(kind, tmp_path):
    path = Path(tmp_path) / f"{kind}.yaml"

    @SETTINGS
    @given(mutated(kind))
    def check(case):
        data, touched = case
        try:
            path.write_text(yaml.safe_dump(data, allow_unicode=True))
        except (yaml.YAMLError, ValueError):  # a value PyYAML cannot write
            return
        with hang_guard():
            try:
                FROM_FILE[kind](path)
            except ConfigError as exc:
                _check_rejection(exc, touched, where=str(path))

    check()


@pytest.mark.parametrize("kind", ["scenario", "profile", "wind", "nodes"])
def test_random_bytes_and_random_yaml_are_config_errors_naming_the_file(kind, tmp_path):
    path = Path(tmp_path) / "random.yaml"
    documents = st.one_of(
        st.binary(max_size=300),
        VALUES.map(lambda v: yaml.safe_dump(v).encode()),
        st.text(alphabet="[]{}:,&*!- \n'\"ab01e.#|>?", max_size=200).map(str.encode),
    )

    @SETTINGS
    @given(documents)
    def check(content):
        path.write_bytes(content)
        with hang_guard():
            try:
                (files.node_parameters if kind == "nodes" else FROM_FILE[kind])(path)
            except ConfigError as exc:
                # a document this random is never a whole valid one: the error names the file
                # or, when it parsed to a mapping, one of its keys
                message = str(exc)
                assert len(message) <= MAX_MESSAGE_CHARS
                assert str(path) in message or message.startswith(f"{kind} "), message
            # (a node parameter file in the ``/**: ros__parameters:`` layout may be valid)

    check()
