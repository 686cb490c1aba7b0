"""The run's environment: the loopback transport, a free domain held, the run token (no rclpy)."""

from __future__ import annotations

import socket
import xml.etree.ElementTree as ET

import pytest

from lander_msgs_py import rosenv

pytestmark = pytest.mark.pure

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_the_loopback_profile_allows_loopback_and_shared_memory_only():
    root = ET.parse(rosenv.LOOPBACK_PROFILE).getroot()
    transports = root.findall(".//f:transport_descriptor", NS)
    kinds = {t.findtext("f:transport_id", namespaces=NS): t.findtext("f:type", namespaces=NS)
             for t in transports}  # fmt: skip
    assert sorted(kinds.values()) == ["SHM", "UDPv4"]
    (udp,) = [t for t in transports if t.findtext("f:type", namespaces=NS) == "UDPv4"]
    assert [a.text for a in udp.findall("f:interfaceWhiteList/f:address", NS)] == ["127.0.0.1"]
    participant = root.find(".//f:participant", NS)
    assert participant.get("is_default_profile") == "true"
    rtps = participant.find("f:rtps", NS)
    assert rtps.findtext("f:useBuiltinTransports", namespaces=NS) == "false"
    used = [t.text for t in rtps.findall("f:userTransports/f:transport_id", NS)]
    assert sorted(used) == sorted(kinds)
    for key in ("metatrafficUnicastLocatorList", "initialPeersList"):
        addresses = [a.text for a in rtps.findall(f"f:builtin/f:{key}//f:address", NS)]
        assert addresses == ["127.0.0.1"], key


def test_a_child_gets_the_loopback_transport_whatever_its_parent_had(tmp_path):
    base = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "FASTRTPS_DEFAULT_PROFILES_FILE": "x"}
    env = rosenv.child_env(domain_id=7, log_dir=tmp_path, base=base)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    for var in rosenv.PROFILE_VARS:
        assert env[var] == str(rosenv.LOOPBACK_PROFILE)
    assert rosenv.LOOPBACK_PROFILE.is_file()
    assert env["ROS_DOMAIN_ID"] == "7" and env["ROS_LOG_DIR"] == str(tmp_path)


def test_network_opens_the_subnet_and_keeps_a_users_profile(tmp_path):
    base = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/my/profile.xml"}
    env = rosenv.child_env(domain_id=7, log_dir=tmp_path, base=base, network=True)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/my/profile.xml"
    assert "FASTDDS_DEFAULT_PROFILES_FILE" not in env


@pytest.mark.parametrize(
    ("given", "range_", "profile"),
    [
        ({}, "SYSTEM_DEFAULT", str(rosenv.LOOPBACK_PROFILE)),
        ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, "SUBNET", None),
        ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}, "LOCALHOST", "/mine.xml"),
    ],
    ids=["nothing-set", "range-set", "profile-set"],
)
def test_a_node_started_by_hand_keeps_what_its_environment_says(tmp_path, given, range_, profile):
    env = rosenv.apply_defaults(dict(given, ROS_LOG_DIR=str(tmp_path)))
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == range_
    assert env.get("FASTRTPS_DEFAULT_PROFILES_FILE") == profile


def test_ports_belong_to_domains_by_the_rtps_mapping():
    assert rosenv.domain_of_port(7400) == 0
    assert rosenv.domain_of_port(7400 + 250 * 42 + 11) == 42
    assert rosenv.domain_of_port(7000) is None  # Fast DDS's shared-memory ports, any domain
    assert rosenv.domains_in_use([7410, 7400 + 250 * 5 + 249, 7001, 55555]) == {
        0,
        5,
        192,
    }  # 55555: an ephemeral port, beyond the domains picked


def test_the_socket_table_is_read_for_every_ip_family(tmp_path):
    header = "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid\n"
    v4 = header + "   0: 0100007F:1CF2 00000000:0000 07 00000000:00000000 00:00 0 0 0 1 0\n"
    v6 = header + (
        "   0: 00000000000000000000000001000000:4E2A 00000000000000000000000000000000:0000"
        " 07 00000000:00000000 00:00 0 0 0 2 0\n"
    )
    (tmp_path / "udp").write_text(v4)
    (tmp_path / "udp6").write_text(v6)
    assert rosenv.bound_udp_ports(tmp_path) == {0x1CF2, 0x4E2A}
    assert rosenv.bound_udp_ports(tmp_path / "none") is None


def test_a_taken_domain_is_never_picked(monkeypatch):
    monkeypatch.setattr(rosenv, "domains_in_use", lambda: {5, 6, 7})
    assert rosenv.pick_domain_id(seed=4) == 8  # the seed's own (5) and the next two are taken
    assert rosenv.pick_domain_id(seed=0) == 1
    assert rosenv.pick_domain_id(seed=0, exclude={1, 2}) == 3
    for _ in range(20):
        assert rosenv.pick_domain_id() not in {5, 6, 7}


def test_a_reserved_domain_shows_as_taken_until_released():
    first = rosenv.reserve_domain(seed=40)
    try:
        assert first.domain_id in rosenv.domains_in_use()
        second = rosenv.reserve_domain(seed=40)
        try:
            assert second.domain_id != first.domain_id
        finally:
            second.close()
        # the reservation port is held: nobody else binds it
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        with pytest.raises(OSError):
            probe.bind(("127.0.0.1", rosenv.reservation_port(first.domain_id)))
        probe.close()
    finally:
        first.close()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", rosenv.reservation_port(first.domain_id)))  # free again
    probe.close()


@pytest.mark.parametrize(
    ("expected", "given", "refusal"),
    [
        ("", "", ""),
        ("", "anything", ""),
        ("abc", "abc", ""),
        ("abc", "", "run_token: missing"),
        ("abc", "abd", "run_token: not this run's token"),
        ("abc", "abcd", "run_token: not this run's token"),
    ],
)
def test_a_token_is_checked_only_by_a_node_that_has_one(expected, given, refusal):
    assert rosenv.token_refusal(expected, given).startswith(refusal)
    assert bool(rosenv.token_refusal(expected, given)) == bool(refusal)


def test_run_tokens_are_fresh():
    tokens = {rosenv.new_run_token() for _ in range(100)}
    assert len(tokens) == 100 and all(len(t) == 32 for t in tokens)
