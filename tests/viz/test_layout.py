"""The shipped Foxglove layout is the one :mod:`lander_viz.layout` makes, and every series it
plots is a numeric field of a topic of the graph."""

from __future__ import annotations

import json
import re

import pytest

from lander_msgs_py import topics
from lander_viz import layout

pytestmark = pytest.mark.pure

NUMERIC = {"double", "float", "int32", "uint32", "int64", "uint64", "uint8", "int8", "boolean"}


def _field_type(msg_class, dotted: str) -> str:
    """The type of ``a.b[2].c`` in a message class, by its field table."""
    current = msg_class
    kind = ""
    for part in dotted.split("."):
        name, index = re.fullmatch(r"(\w+)(\[\d+\])?", part).groups()
        fields = current.get_fields_and_field_types()
        assert name in fields, f"{current.__name__} has no field {name!r}"
        kind = fields[name]
        if index:
            kind = re.sub(r"\[\d+\]$|^sequence<(.*)>$", r"\1", kind)
        if "/" in kind:
            package, type_name = kind.split("/")
            current = topics.import_type(f"{package}/msg/{type_name}")
    return kind


def test_the_shipped_layout_is_up_to_date():
    assert layout.LAYOUT_FILE.read_text() == layout.layout_text()
    assert layout.main(["--check"]) == 0


def test_every_plotted_series_is_a_numeric_field_of_a_graph_topic():
    data = json.loads(layout.LAYOUT_FILE.read_text())
    by_name = {t.name: t for t in topics.ALL_TOPICS}
    plots = {k: v for k, v in data["configById"].items() if k.startswith("Plot!")}
    assert len(plots) == 4
    for config in plots.values():
        for series in config["paths"]:
            topic_name, _, dotted = series["value"].partition(".")
            assert topic_name in by_name, series["value"]
            kind = _field_type(by_name[topic_name].msg_type(), dotted)
            assert kind in NUMERIC, f"{series['value']} is {kind}"


def test_the_3d_panel_follows_the_body_and_shows_the_bridge_topics():
    scene = json.loads(layout.LAYOUT_FILE.read_text())["configById"]["3D!lander"]
    assert scene["followTf"] == "body"
    shown = set(scene["topics"])
    assert {topics.VEHICLE_MARKERS.name, topics.FORCE_MARKERS.name, topics.NAV_PATH.name} <= shown
    assert shown <= {t.name for t in topics.ALL_TOPICS}
