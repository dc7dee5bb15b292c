"""The live view (`run --live`): what a Foxglove WebSocket client gets is what the bag holds, a
viewer that stops reading changes neither the run's numbers nor its bag, and the shipped layout
plots fields that exist.

The clients speak the protocol themselves (subprotocol foxglove.sdk.v1, the one the SDK's server
takes): serverInfo, advertise, subscribe, binary messageData (opcode 1, subscription id, log time,
payload), through the `websockets` package.
"""

import json
import math
import os
import re
import socket
import struct
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest

from support import processes_mentioning
from suspension_config.loader import ConfigWarning, load_config
from suspension_ros import topics as T
from suspension_ros.live_view import COMFORT_TOPIC, LAYOUT_FILE, LiveView, layout, parse_address

websockets = pytest.importorskip("websockets")
pytest.importorskip("foxglove")
from websockets.sync.client import connect  # noqa: E402

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 1


def _config(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_config(name)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Viewer:
    """A client on its own thread: connects (retrying until `deadline`), subscribes to `wanted`
    topics (all with None) as soon as they are advertised, then reads everything, unless `stall`:
    then it stops reading once subscribed (its socket's receive buffer kept small)."""

    def __init__(self, port, wanted, stall=False, deadline=120.0):
        self.port, self.wanted, self.stall, self.deadline = port, wanted, stall, deadline
        self.channels = {}  # topic -> advertised channel
        self.subscribed = {}  # subscription id -> topic
        self.messages = {}  # topic -> [(log time ns, payload bytes)]
        self.server_info = None
        self.done = threading.Event()
        self.error = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _connect(self):
        end = time.monotonic() + self.deadline
        while True:
            sock = socket.socket()
            if self.stall:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            try:
                sock.connect(("127.0.0.1", self.port))
                return connect(f"ws://127.0.0.1:{self.port}", sock=sock, subprotocols=[SUBPROTOCOL],
                               max_queue=1 if self.stall else 4096, max_size=None,
                               close_timeout=0.5 if self.stall else 10)  # a stalled client's close is not answered
            except OSError:
                sock.close()
                if time.monotonic() > end:
                    raise
                time.sleep(0.02)

    def _run(self):
        try:
            with self._connect() as ws:
                assert ws.subprotocol == SUBPROTOCOL
                while True:
                    try:
                        frame = ws.recv(timeout=60)
                    except websockets.ConnectionClosed:
                        return
                    if isinstance(frame, str):
                        self._on_text(ws, json.loads(frame))
                        if self.stall and self.subscribed:
                            self.done.wait()  # keep the connection, read nothing more
                            return
                    else:
                        op, sub, log_time = struct.unpack_from("<BIQ", frame)
                        assert op == MESSAGE_DATA
                        self.messages.setdefault(self.subscribed[sub], []).append((log_time, frame[13:]))
        except Exception as exc:  # noqa: BLE001 - handed to the test
            self.error = exc
        finally:
            self.done.set()

    def _on_text(self, ws, message):
        if message["op"] == "serverInfo":
            self.server_info = message
        elif message["op"] == "advertise":
            for channel in message["channels"]:
                self.channels[channel["topic"]] = channel
            topics = sorted(self.channels) if self.wanted is None else self.wanted
            if not self.subscribed and all(t in self.channels for t in topics):
                self.subscribed = {i: t for i, t in enumerate(topics)}
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": i, "channelId": self.channels[t]["id"]} for i, t in self.subscribed.items()]}))

    def close(self, timeout=30.0):
        self.done.set()
        self._thread.join(timeout)


# ---------------------------------------------------------------- without ROS


@pytest.mark.parametrize("text, address", [("", ("127.0.0.1", 8765)), ("9000", ("127.0.0.1", 9000)),
                                           (":9000", ("127.0.0.1", 9000)), ("0.0.0.0:9001", ("0.0.0.0", 9001)),
                                           ("[::1]:9002", ("::1", 9002)), ("viewer.local:80", ("viewer.local", 80))])
def test_an_address_is_a_port_with_a_host_on_loopback_unless_given(text, address):
    assert parse_address(text) == address


@pytest.mark.parametrize("text", ["x", "127.0.0.1:", "127.0.0.1:0", "127.0.0.1:65536", "::1:9000"])
def test_a_bad_address_is_refused(text):
    with pytest.raises(ValueError, match="live view address"):
        parse_address(text)


def _header(k, frame_id):
    """CDR of a std_msgs/Header: stamp (k s, 7 ns), frame_id."""
    text = frame_id.encode() + b"\0"
    return bytes([0, 1, 0, 0]) + struct.pack("<iII", k, 7, len(text)) + text


def test_a_message_reaches_a_client_as_offered_and_a_stalled_client_holds_up_nothing():
    from suspension_bag import message_definition
    port = free_port()
    view = LiveView(f"127.0.0.1:{port}", [("/stamp", "std_msgs/msg/Header")], comfort=False)
    try:
        reader = Viewer(port, ["/stamp"], deadline=10)
        stalled = Viewer(port, ["/stamp"], stall=True, deadline=10)
        end = time.monotonic() + 10
        while view.summary()["viewers"] < 2 and time.monotonic() < end:
            time.sleep(0.01)
        advertised = reader.channels["/stamp"]
        assert (advertised["encoding"], advertised["schemaName"], advertised["schemaEncoding"]) == \
            ("cdr", "std_msgs/msg/Header", "ros2msg")
        assert advertised["schema"] == message_definition("std_msgs/msg/Header")
        assert reader.server_info["name"] == "suspension-sil"
        # 5 MB at a pace the reader keeps up with; far more than the stalled client's buffers hold
        payloads = [_header(k, "x" * 1000) for k in range(5000)]
        offering = 0.0
        for k, data in enumerate(payloads):
            t0 = time.perf_counter()
            view.offer("/stamp", data, 1_000 + k)
            offering += time.perf_counter() - t0
            if k % 5 == 4:
                time.sleep(0.001)
        time.sleep(1.0)
        summary = view.summary()
        t0 = time.monotonic()
        view.close()
        closing = time.monotonic() - t0
    finally:
        view.close()
    reader.close()
    stalled.close()
    assert reader.error is None and stalled.error is None
    assert offering < 2.0  # a few microseconds each: a viewer that reads nothing does not make them wait
    assert closing < 3.0  # nor does it hold the stop
    received = reader.messages["/stamp"]
    assert [t for t, _ in received] == [1_000 + k for k in range(len(payloads))]
    assert [d for _, d in received] == payloads
    assert summary["viewers"] == 2 and summary["offered"] == summary["sent"] == len(payloads)
    assert summary["viewer_lost_messages"] is True  # the stalled one: its queue overflowed
    assert summary["viewer_lost_count"] is None


def test_the_live_view_imports_no_ros():
    code = ("import sys; from suspension_ros.live_view import LiveView; "
            "LiveView('127.0.0.1:%d', [('/stamp', 'std_msgs/msg/Header')]).close(); "
            "assert not [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'std_msgs')], sys.modules" % free_port())
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# ---------------------------------------------------------------- the layout


def _layout_ids(node, config_by_id):
    if isinstance(node, str):
        tabs = config_by_id[node].get("tabs", [])
        return [node] + [i for tab in tabs for i in _layout_ids(tab["layout"], config_by_id)]
    return _layout_ids(node["first"], config_by_id) + _layout_ids(node["second"], config_by_id)


def _plot_paths(lay):
    return [s for key, panel in lay["configById"].items() if key.startswith("Plot!") for s in panel["paths"]]


def test_the_shipped_layout_is_the_paper_presets_and_every_panel_is_placed():
    lay = json.loads(LAYOUT_FILE.read_text(encoding="utf-8"))
    assert lay == layout(_config("paper"))
    ids = _layout_ids(lay["layout"], lay["configById"])
    assert sorted(ids) == sorted(lay["configById"]) and len(ids) == len(set(ids))


@pytest.mark.parametrize("preset", ["paper", "realistic"])
def test_the_limit_lines_are_the_presets_stroke_and_valve_limits(preset):
    config = _config(preset)
    lines = {p["label"]: float(p["value"]) for p in _plot_paths(layout(config)) if p["label"][0] in "+-"}
    s_max, u_max = config.shared["strut.stroke_max"], config.shared["valve.max_flow"]
    assert lines == {"+s_c,max": s_max, "-s_c,max": -s_max, "+u_max": u_max, "-u_max": -u_max}


_STEP = re.compile(r'\.(\w+)|\[(\d+)\]|\[:\]\{(\w+)=="([^"]*)"\}')


def _evaluate(path, message):
    """The values a Foxglove message path (fields, [index], [:]{field=="value"} filters) gives on
    `message` (a ROS message or, for JSON, a dict), after the topic name."""
    rest = path[len(path.split(".")[0]):]
    values, at = [message], 0
    for step in _STEP.finditer(rest):
        assert step.start() == at, f"{path}: cannot read {rest[at:]!r}"
        at = step.end()
        field, index, key, wanted = step.groups()
        if field:
            values = [v[field] if isinstance(v, dict) else getattr(v, field) for v in values]
        elif index:
            values = [v[int(index)] for v in values]
        else:
            values = [e for v in values for e in v if getattr(e, key) == wanted]
    assert at == len(rest), f"{path}: cannot read {rest[at:]!r}"
    return values


# ---------------------------------------------------------------- graph runs


#: graph time of the runs with and without a stalled viewer [s]: its stream (about 3 MB/s) must
#: outgrow what the server side buffers for one client (the socket, the SDK's queue: 3 to 4 MB) to
#: make the SDK drop
STALLED_DURATION = 2.0


#: the duration of conftest's `recorded` run, which the watched run repeats
RECORDED_DURATION = 1.0


def _graph_run(tmp_path_factory, domain, duration, viewer=None):
    """A composed run of the default scenario; with `viewer` ("reading" or "stalled") --live on a
    free port and that client."""
    out = tmp_path_factory.mktemp(viewer or "alone")
    port = free_port()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, "-m", "suspension_sil", "run", "--composed", "--duration", repr(duration),
                             "--out", str(out), "--domain-id", str(domain)]
                            + (["--live", f"127.0.0.1:{port}"] if viewer else []), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    client = viewer and Viewer(port, None if viewer == "stalled" else ["/body/accel", COMFORT_TOPIC],
                               stall=viewer == "stalled")
    try:
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
        if client:
            client.close()
    assert proc.returncode == 0, stderr
    assert client is None or client.error is None, client.error
    assert not processes_mentioning(str(out))
    return {"out": out, "port": port, "viewer": client, "stdout": stdout,
            "report": json.loads((out / "report.json").read_text())}


@pytest.fixture(scope="module")
def watched(tmp_path_factory, ros_domain):
    """The `recorded` run's scenario, watched by a client that reads /body/accel and the comfort."""
    return _graph_run(tmp_path_factory, ros_domain(), RECORDED_DURATION, "reading")


@pytest.fixture(scope="module")
def stalled(tmp_path_factory, ros_domain):
    """A run watched by a client that subscribes to every channel, then reads nothing, and the
    same run alone."""
    return (_graph_run(tmp_path_factory, ros_domain(), STALLED_DURATION, "stalled"),
            _graph_run(tmp_path_factory, ros_domain(), STALLED_DURATION))


def _bag_raw(bag, topic):
    from suspension_bag import read_raw
    return [m for m in read_raw(bag, [topic])]


@pytest.mark.graph
def test_the_run_says_where_it_serves(watched):
    url = f"ws://127.0.0.1:{watched['port']}"
    assert f"live view on {url}" in watched["stdout"].splitlines()[0]  # the status line, before the run
    view = watched["report"]["live_view"]
    assert view["url"] == url and view["viewers"] == 1
    assert view["viewer_lost_messages"] is False  # it kept up
    recorded = sum(t["recorded"] for t in watched["report"]["topics"].values())
    comfort_messages = watched["report"]["topics"][T.COMFORT]["recorded"]
    assert view["offered"] == recorded + comfort_messages  # every recorded message, and the JSON comfort


@pytest.mark.graph
def test_the_viewer_gets_the_bags_channels_with_its_schemas(watched):
    from mcap.reader import make_reader
    with open(watched["out"] / "run.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    in_bag = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    advertised = watched["viewer"].channels
    assert set(advertised) == set(in_bag) | {COMFORT_TOPIC}
    for topic, schema in in_bag.items():
        channel = advertised[topic]
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == ("cdr", "ros2msg", schema.name)
        assert channel["schema"].encode() == schema.data
    assert advertised[COMFORT_TOPIC]["encoding"] == "json"


@pytest.mark.graph
def test_body_accelerations_served_are_the_bags_for_the_same_ticks(watched):
    from geometry_msgs.msg import AccelStamped
    from rclpy.serialization import deserialize_message
    dt_ns = T.period_ns(_config("paper").shared["control_rate_hz"])
    n = int(round(RECORDED_DURATION * 1e9 / dt_ns))
    bag = {}
    for m in _bag_raw(watched["out"] / "run.mcap", "/body/accel"):
        msg = deserialize_message(m.data, AccelStamped)
        bag[T.stamp_tick(msg.header.stamp, dt_ns)] = (m.log_time_ns, T.accel_core(msg))
    served = [(log_time, deserialize_message(data, AccelStamped)) for log_time, data in
              watched["viewer"].messages["/body/accel"]]
    ticks = [T.stamp_tick(msg.header.stamp, dt_ns) for _, msg in served]
    assert len(ticks) > n // 2
    assert ticks == list(range(ticks[0], n + 1))  # from its subscription to the end, none lost
    for (log_time, msg), k in zip(served, ticks):
        assert (log_time, T.accel_core(msg)) == bag[k]


@pytest.mark.graph
def test_live_comfort_served_is_the_bags_and_ends_on_the_reports(watched):
    from suspension_bag import read_messages
    report = watched["report"]
    dt_ns = T.period_ns(_config("paper").shared["control_rate_hz"])
    recorded = []
    for m in read_messages(watched["out"] / "run.mcap", [T.COMFORT]):
        values = T.diagnostic_status(m.message.status[0])[2]
        recorded.append((T.stamp_tick(m.message.header.stamp, dt_ns), values["Jc"], values["Ja"]))
    served = [json.loads(data) for _, data in watched["viewer"].messages[COMFORT_TOPIC]]
    nan = lambda v: math.nan if v is None else v  # noqa: E731
    got = [(s["tick"], nan(s["Jc"]), nan(s["Ja"])) for s in served]
    start = len(recorded) - len(got)
    assert start >= 0
    np.testing.assert_array_equal(np.array(got, dtype=float), np.array(recorded[start:], dtype=float))
    final = served[-1]
    assert final["tick"] == int(round(RECORDED_DURATION * 1e9 / dt_ns))
    assert final["Jc"] == pytest.approx(report["Jc"], rel=1e-12)
    assert final["Ja"] == pytest.approx(report["Ja"], rel=1e-12)
    assert final["wk_rms_m_s2"] == pytest.approx(report["metrics"]["wk_rms_m_s2"], rel=1e-12)
    assert final["passive_wk_rms_m_s2"] == pytest.approx(report["metrics"]["passive_wk_rms_m_s2"], rel=1e-12)


def _per_tick_messages(run_out, report):
    """{topic: [repr of each message]} of the per-tick topics: decoded, since the CDR of two runs
    differs in its alignment padding (whatever the serialiser's buffer held), and as repr so that
    NaN entries compare equal."""
    from suspension_bag import read_messages
    out = {t.name: [] for t in T.topics(report["nodes"]) if t.per_tick}
    for m in read_messages(run_out / "run.mcap", sorted(out)):
        out[m.topic].append(repr(m.message))
    return out


def _same_run(live, alone):
    report, other = live["report"], alone["report"]
    assert (report["Jc"], report["Ja"], report["metrics"]) == (other["Jc"], other["Ja"], other["metrics"])
    # every per-tick message as the run without a viewer recorded it; the wall-clock topics
    # (/diagnostics, /metrics/ack, /metrics/comfort) differ in count between any two runs, so of
    # them: none lost
    assert _per_tick_messages(live["out"], report) == _per_tick_messages(alone["out"], other)
    assert all(t["recorded"] == t["expected"] for t in report["topics"].values())


@pytest.mark.graph
def test_a_reading_viewer_changes_neither_the_numbers_nor_the_bag(watched, recorded):
    _same_run(watched, recorded)


@pytest.mark.graph
def test_a_viewer_that_stops_reading_loses_messages_but_the_run_and_its_bag_do_not(stalled):
    live, alone = stalled
    _same_run(live, alone)
    view = live["report"]["live_view"]
    assert view["viewers"] == 1 and view["viewer_lost_messages"] is True
    assert "a viewer lost messages" in live["stdout"]


@pytest.mark.graph
def test_every_plotted_path_reads_a_number_from_the_bag_and_the_live_comfort(watched, recorded):
    from suspension_bag import read_messages
    lay = json.loads((watched["out"] / "foxglove_layout.json").read_text(encoding="utf-8"))
    assert lay == layout(_config("paper"))
    last = {}
    for m in read_messages(recorded["bag"]):
        last[m.topic] = m.message
    last[COMFORT_TOPIC] = json.loads(watched["viewer"].messages[COMFORT_TOPIC][-1][1])
    for series in _plot_paths(lay):
        path = series["value"]
        if not path.startswith("/"):
            float(path)  # a reference line
            continue
        values = _evaluate(path, last[path.split(".")[0]])
        assert len(values) == 1 and math.isfinite(float(values[0])), path
    for key, panel in lay["configById"].items():
        if key.startswith("Diagnostic"):
            assert panel["topicToRender"] in last
        if key.startswith("DiagnosticStatusPanel!"):
            names = {(s.hardware_id, s.name) for m in read_messages(recorded["bag"], [panel["topicToRender"]])
                     for s in m.message.status}
            assert (panel["selectedHardwareId"], panel["selectedName"]) in names

