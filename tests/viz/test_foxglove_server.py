"""``lander_viz.foxglove_node`` as a process: a Foxglove-protocol client subscribes and decodes,
a latched topic reaches a late client, and by default the server listens on loopback only.

All traffic goes to 127.0.0.1."""

from __future__ import annotations

import json
import os
import queue
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph

#: The WebSocket subprotocols of the Foxglove protocol this SDK speaks.
SUBPROTOCOLS = ["foxglove.sdk.v1"]
#: Binary opcode of a message on a subscribed channel.
OP_MESSAGE_DATA = 0x01
START_TIMEOUT_S = 30.0
RECEIVE_TIMEOUT_S = 20.0


def _start(env: dict, *ros_args: str) -> tuple[subprocess.Popen, int, queue.Queue]:
    """The node with ``port:=0``; returns it, the port it printed, and its further output."""
    argv = [sys.executable, "-m", "lander_viz.foxglove_node", "--ros-args", "-p", "port:=0"]
    proc = subprocess.Popen(
        [*argv, *ros_args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    from lander_viz.foxglove_node import LISTENING_PREFIX

    deadline = time.monotonic() + START_TIMEOUT_S
    seen = []
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.2)
        except queue.Empty:
            assert proc.poll() is None, "".join(seen)
            continue
        seen.append(line)
        if line.startswith(LISTENING_PREFIX):
            url = line[len(LISTENING_PREFIX) :].strip()
            assert url.startswith("ws://127.0.0.1:"), url
            return proc, int(url.rsplit(":", 1)[1]), lines
    proc.kill()
    raise AssertionError("the server never said it was listening:\n" + "".join(seen))


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=5)


class Publisher:
    """An in-process rclpy node publishing what the test hands it, spun in a thread."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("fake_graph", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _odometry(i: int):
    from nav_msgs.msg import Odometry

    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = "world", "body"
    msg.header.stamp.sec = i
    msg.pose.pose.position.x, msg.pose.pose.position.z = 40.0, 100.0 - i
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.z = -2.5
    return msg


class Client:
    """A minimal Foxglove WebSocket client: channels advertised, subscriptions, messages."""

    def __init__(self, port: int) -> None:
        from websockets.sync.client import connect

        self.ws = connect(
            f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10, legacy=True
        )
        assert self.ws.subprotocol in SUBPROTOCOLS
        self.channels: dict[str, dict] = {}
        self.frames: dict[str, int] = {}  # frames received, by kind (for failure messages)
        self._next_id = 1

    def _recv(self, timeout_s: float):
        """The next frame (None on time-out); advertisements are noted on the way."""
        try:
            frame = self.ws.recv(timeout=max(timeout_s, 0.0))
        except TimeoutError:
            return None
        kind = "binary" if isinstance(frame, bytes) else json.loads(frame)["op"]
        self.frames[kind] = self.frames.get(kind, 0) + 1
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "status":
                self.frames.setdefault("status messages", []).append(msg.get("message"))
            if msg["op"] in ("advertise", "unadvertise"):
                self.frames.setdefault("log", []).append(
                    (
                        msg["op"],
                        [(c.get("topic"), c.get("id")) for c in msg.get("channels", [])],
                        msg.get("channelIds"),
                    )
                )
            if msg["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in msg["channels"]})
        return frame

    def wait_for_channel(self, topic: str, timeout_s: float) -> dict:
        deadline = time.monotonic() + timeout_s
        while topic not in self.channels:
            left = deadline - time.monotonic()
            assert left > 0, f"{topic} never advertised; have {sorted(self.channels)}"
            self._recv(left)
        return self.channels[topic]

    def subscribe(self, channel: dict) -> int:
        sub_id, self._next_id = self._next_id, self._next_id + 1
        request = {"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": channel["id"]}]}
        self.ws.send(json.dumps(request))
        return sub_id

    def next_message(self, sub_id: int, timeout_s: float) -> bytes:
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            assert left > 0, (
                f"no message on subscription {sub_id} in {timeout_s} s; frames seen: {self.frames}"
            )
            frame = self._recv(left)
            if isinstance(frame, bytes) and frame[0] == OP_MESSAGE_DATA:
                got_id, _log_time_ns = struct.unpack_from("<IQ", frame, 1)
                if got_id == sub_id:
                    return frame[13:]

    def close(self) -> None:
        self.ws.close()


def _decoder(channel: dict):
    """Decode with nothing but what the server advertised: its ros2msg schema."""
    from mcap_ros2._dynamic import generate_dynamic

    assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
    return generate_dynamic(channel["schemaName"], channel["schema"])[channel["schemaName"]]


def test_a_foxglove_client_subscribes_to_odometry_and_decodes_it(child_env):
    from lander_msgs_py import topics

    publisher = Publisher()
    odom_pub = topics.publisher(publisher.node, topics.ODOMETRY)
    vehicle_pub = topics.publisher(publisher.node, topics.VEHICLE_MARKERS)
    proc, port, _lines = _start(child_env)
    client = None
    try:
        # latched, published once before any client connects
        from visualization_msgs.msg import Marker, MarkerArray

        markers = MarkerArray(markers=[Marker(ns="body", id=0, type=Marker.TRIANGLE_LIST)])
        vehicle_pub.publish(markers)
        client = Client(port)
        channel = client.wait_for_channel(topics.ODOMETRY.name, RECEIVE_TIMEOUT_S)
        assert channel["schemaName"] == topics.ODOMETRY.type_name
        assert "MSG: geometry_msgs/msg/Pose" in channel["schema"]  # nested types included
        sub = client.subscribe(channel)
        stop = threading.Event()

        def pump() -> None:
            i = 0
            while not stop.is_set():
                odom_pub.publish(_odometry(i % 50))
                i += 1
                time.sleep(0.05)

        pumping = threading.Thread(target=pump, daemon=True)
        pumping.start()
        try:
            decoded = _decoder(channel)(client.next_message(sub, RECEIVE_TIMEOUT_S))
        finally:
            stop.set()
            pumping.join(timeout=5)
        assert decoded.header.frame_id == "world" and decoded.child_frame_id == "body"
        i = decoded.header.stamp.sec
        assert decoded.pose.pose.position.x == 40.0
        assert decoded.pose.pose.position.z == 100.0 - i
        assert decoded.twist.twist.linear.z == -2.5

        # the vehicle markers were published once, before any client came
        vehicle = client.wait_for_channel(topics.VEHICLE_MARKERS.name, RECEIVE_TIMEOUT_S)
        got = _decoder(vehicle)(client.next_message(client.subscribe(vehicle), RECEIVE_TIMEOUT_S))
        assert [(m.ns, m.type) for m in got.markers] == [("body", Marker.TRIANGLE_LIST)]
        # a client that subscribes now still gets them: the server sends them again
        late = Client(port)
        try:
            vehicle = late.wait_for_channel(topics.VEHICLE_MARKERS.name, RECEIVE_TIMEOUT_S)
            again = _decoder(vehicle)(late.next_message(late.subscribe(vehicle), RECEIVE_TIMEOUT_S))
            assert [(m.ns, m.type) for m in again.markers] == [("body", Marker.TRIANGLE_LIST)]
        finally:
            late.close()
    finally:
        if client is not None:
            client.close()
        _stop(proc)
        publisher.close()


# --- the socket table -------------------------------------------------------------------------

_LISTEN = "0A"


def _listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(local address, port) of every TCP socket of ``pid`` in state LISTEN, from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[len("socket:[") : -1])
    out = []
    for table, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        for row in Path(table).read_text().splitlines()[1:]:
            cols = row.split()
            local, state, inode = cols[1], cols[3], cols[9]
            if state != _LISTEN or inode not in inodes:
                continue
            address_hex, port_hex = local.split(":")
            raw = bytes.fromhex(address_hex)
            # /proc prints each 32-bit word in host (little-endian) order
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
            out.append((socket.inet_ntop(family, raw), int(port_hex, 16)))
    return out


def test_by_default_the_server_listens_on_loopback_only(child_env):
    proc, port, _lines = _start(child_env)
    try:
        listening = _listening_sockets(proc.pid)
    finally:
        _stop(proc)
    assert (("127.0.0.1", port)) in listening, listening
    assert all(address == "127.0.0.1" for address, _ in listening), listening
