"""`suspension-sil replay`: the pacing logic on given times, the playlist of a bag, the player
publishing into a Python subscriber (nothing lost, pause and step through the services), and the
round trip: a recorded run's /road replayed into a fresh graph that follows its plant's /clock,
recorded again, equals the first recording message for message (decoded).
"""

import json
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from support import WaitTimeout, holds, wait_for
from suspension_bag import BagWriter, TopicNotInBagError, read_messages, read_metadata
from suspension_ros import topics as T
from suspension_ros.playback import Pacer, ReplayError, Selection, load_playlist, parse_remap

rclpy = pytest.importorskip("rclpy")
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

DT_NS = 1_000_000
LOG0 = 1_700_000_000_000_000_000


# ---------------------------------------------------------------- pacing, no clock


def test_rate_scales_playback_time():
    pacer = Pacer([0.0, 0.1, 0.2, 0.4], [1, 2, 3, 4], rate=2.0)
    pacer.start(10.0)
    assert pacer.due(10.0) == (0, 1)
    pacer.sent(1, 10.0)
    assert pacer.due(10.049) == (1, 1)  # 0.098 s of bag time
    assert pacer.due(10.1) == (1, 3)    # 0.2 s of bag time
    pacer.sent(2, 10.1)
    assert pacer.wait(10.1) == pytest.approx(0.05, abs=1e-9) and pacer.due(10.199) == (3, 3)
    assert pacer.due(10.2) == (3, 4)


def test_pause_resume_and_step_whole_ticks():
    times = [0.0, 0.0, 0.001, 0.001, 0.001, 0.002, 0.003]  # four ticks: 2, 3, 1 and 1 messages
    pacer = Pacer(times, load_tick_ends(times), paused=True)
    pacer.start(0.0)
    assert pacer.due(100.0) == (0, 0)  # paused: nothing, however late
    assert pacer.step(2) == 5
    assert pacer.due(100.0) == (0, 5)
    pacer.sent(5, 100.0)
    assert pacer.step(1) == 1 and pacer.due(100.0) == (5, 6)
    pacer.sent(1, 100.0)
    assert pacer.resume(200.0) and not pacer.step(1)  # stepping works while paused only
    assert pacer.due(200.0005) == (6, 6)  # resumed from the last stepped tick (0.002 s), not from 0
    assert pacer.due(200.001) == (6, 7)
    pacer.sent(1, 200.001)
    assert pacer.done


def load_tick_ends(times):
    times = np.asarray(times)
    return np.append(np.flatnonzero(np.diff(times) > 0) + 1, len(times))


def test_max_rate_budget_spreads_a_burst():
    pacer = Pacer(np.zeros(100), [100], max_rate=1000.0)  # 100 messages due at once
    pacer.start(0.0)
    sent, now = 0, 0.0
    while not pacer.done:
        first, last = pacer.due(now)
        pacer.sent(last - first, now)
        sent += last - first
        now += 0.001
    assert 0.095 <= now <= 0.105  # 1000 messages/s: the burst takes 0.1 s
    assert pacer.max_lag == pytest.approx(now - 0.001, abs=2e-3)


def test_follow_an_external_clock_with_lookahead():
    pacer = Pacer([0.0, 0.001, 0.002, 0.003, 0.004], [1, 2, 3, 4, 5], follow=True, lookahead=0.001)
    pacer.start(0.0)
    assert pacer.due(5.0) == (0, 2)  # before any clock: up to the lookahead
    pacer.sent(2, 5.0)
    pacer.on_clock(7.0)             # the external clock's own origin does not matter
    assert pacer.due(6.0) == (2, 2)
    pacer.on_clock(7.002)
    assert pacer.due(6.0) == (2, 4)


def test_loop_starts_again():
    pacer = Pacer([0.0, 0.5], [1, 2], loop=True)
    pacer.start(0.0)
    pacer.sent(pacer.due(0.0)[1], 0.0)
    pacer.sent(len(range(*pacer.due(0.5))), 0.5)
    assert pacer.loops == 1 and not pacer.done and pacer.due(0.5) == (0, 1)
    with pytest.raises(ReplayError, match="cannot loop"):
        Pacer([0.0], [1], loop=True, follow=True)


# ---------------------------------------------------------------- playlist


def write_bag(path, ticks, road_first=True):
    """A small run-like bag: per tick /road then /clock (or the other way), /diagnostics once."""
    msgs = T.Messages(DT_NS)
    with BagWriter(path, {"seed": "7"}) as bag:
        for topic, type_name in ((T.ROAD, "sensor_msgs/msg/JointState"), (T.CLOCK, "rosgraph_msgs/msg/Clock")):
            bag.add_topic(topic, type_name)
        bag.add_topic(T.DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray")
        for k in range(ticks):
            road = serialize_message(msgs.road([1e-3 * k, -1e-3 * k, 2e-3 * k, 0.5], k))
            clock = serialize_message(msgs.clock(k))
            order = [(T.ROAD, road), (T.CLOCK, clock)] if road_first else [(T.CLOCK, clock), (T.ROAD, road)]
            for j, (topic, data) in enumerate(order):
                bag.write(topic, data, LOG0 + 3_000_000 * k + j)  # logged 3 ms apart: a slow graph
            if k == 2:
                from diagnostic_msgs.msg import DiagnosticArray
                bag.write(T.DIAGNOSTICS, serialize_message(DiagnosticArray()), LOG0 + 3_000_000 * k + 2)
    return path


def test_clock_time_base_puts_each_message_at_the_bag_clock(tmp_path):
    bag = write_bag(tmp_path / "b.mcap", 10)
    pl = load_playlist(bag, Selection())
    assert pl.time_base == "clock"
    names = np.array([pl.topics[i][0] for i in pl.topic])
    road_times = pl.times[names == T.ROAD]
    # /road k is logged just before /clock k, so it carries clock k - 1 (k = 0: the first clock's value)
    assert np.allclose(road_times, [0.0] + [1e-3 * (k - 1) for k in range(1, 10)])
    assert len(pl.tick_ends()) == 10
    log = load_playlist(bag, Selection(topics=[T.ROAD], time_base="log"))
    assert np.allclose(log.times, 3e-3 * np.arange(10))  # log time runs 3 times slower here


def test_selection_offset_duration_remap(tmp_path):
    bag = write_bag(tmp_path / "b.mcap", 20, road_first=False)
    pl = load_playlist(bag, Selection(topics=[T.ROAD, T.CLOCK], exclude=[T.CLOCK], remap={T.ROAD: "/road_in"},
                                      start_offset=0.005, duration=0.004))
    assert [t[0] for t in pl.topics] == ["/road_in"] and pl.topics[0][2] == T.ROAD
    assert np.allclose(pl.times, 1e-3 * np.arange(5)) and pl.start == pytest.approx(0.005)
    with pytest.raises(ReplayError, match="not played"):
        load_playlist(bag, Selection(exclude=[T.ROAD], remap={T.ROAD: "/x"}))
    with pytest.raises(TopicNotInBagError, match="/nope"):
        load_playlist(bag, Selection(topics=["/nope"]))
    with pytest.raises(ReplayError, match="FROM|recorded_name"):
        parse_remap("/road=/x")


# ---------------------------------------------------------------- the player node


class Listener:
    """A Python subscriber (the default executor) in a context of its own domain, collecting
    (topic, message) and calling the player's services. Its queue holds every message of a test,
    so what it misses was never delivered (lost at the start or the end), whatever the machine's
    speed; how fast a subscriber with a short queue keeps up is bench/replay_speed.py's figure."""

    def __init__(self, domain_id, topics):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("listener", context=self.context)
        self.got = []
        for topic, cls in topics:
            self.node.create_subscription(cls, topic, lambda m, t=topic: self.got.append((t, m)), 10000)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: BLE001 - shutdown while spinning
            pass

    def call(self, service, timeout=10.0, idempotent=False):
        """The Trigger response of `service`. A service can be discovered before it has matched the
        client's request writer, so a first request may be lost: an idempotent call is sent again
        until answered."""
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=timeout), service
        end = time.monotonic() + timeout
        while True:
            future = client.call_async(Trigger.Request())
            try:
                wait_for(future.done, 1.0 if idempotent else timeout, f"the answer of {service}")
                return future.result()
            except WaitTimeout:
                if time.monotonic() >= end:
                    raise

    def wait_count(self, count, timeout=20.0):
        """How many messages it got, once it has `count` (fails after `timeout` s naming how many)."""
        wait_for(lambda: len(self.got) >= count, timeout,
                 lambda: f"{count} messages at the listener (it got {len(self.got)})", interval=0.02)
        return len(self.got)

    def close(self):
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=2.0)
        self.node.destroy_node()


def _replay(bag, *args):
    return subprocess.Popen([sys.executable, "-m", "suspension_sil", "replay", str(bag), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_player_loses_nothing_and_keeps_order(tmp_path, ros_domain):
    ticks = 3000  # 6000 messages in 3 s of bag time, played 10 times faster: the max rate decides
    bag = write_bag(tmp_path / "b.mcap", ticks)
    domain = ros_domain()
    listener = Listener(domain, [(T.ROAD, JointState), (T.CLOCK, Clock)])
    try:
        proc = _replay(bag, "--rate", "10", "--exclude", T.DIAGNOSTICS, "--domain-id", str(domain), "--json")
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        assert listener.wait_count(2 * ticks) == 2 * ticks
    finally:
        listener.close()
    report = json.loads(out)
    assert report["published"] == {T.ROAD: ticks, T.CLOCK: ticks} and report["messages"] == 2 * ticks
    expected = [(m.topic, m.message) for m in read_messages(bag, [T.ROAD, T.CLOCK])]
    for topic in (T.ROAD, T.CLOCK):
        assert [m for t, m in listener.got if t == topic] == [m for t, m in expected if t == topic]
    assert report["wall_time_s"] >= 2 * ticks / 2000.0 * 0.95  # held to its max rate


def test_start_paused_then_step_ticks_then_resume(tmp_path, ros_domain):
    bag = write_bag(tmp_path / "b.mcap", 50, road_first=False)  # /road k at /clock k: one sample a tick
    domain = ros_domain()
    listener = Listener(domain, [(T.ROAD, JointState)])
    try:
        proc = _replay(bag, "--topics", T.ROAD, "--start-paused", "--domain-id", str(domain), "--json",
                       "--ros-args", "-p", "step_ticks:=5", "-r", "__node:=road_player")
        response = listener.call("/road_player/pause", idempotent=True)  # the services answer while paused...
        assert not response.success and response.message == "already paused"
        holds(lambda: listener.got == [], 0.3, "nothing published before a step")
        response = listener.call("/road_player/step")
        assert response.success and "5 tick" in response.message
        assert listener.wait_count(5) == 5
        holds(lambda: len(listener.got) == 5, 0.2, "exactly the five stepped ticks")
        assert listener.call("/road_player/resume").success
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert listener.wait_count(50) == 50
    finally:
        listener.close()
    stamps = [T.stamp_tick(m.header.stamp, DT_NS) for _, m in listener.got]
    assert stamps == list(range(50))
    assert json.loads(out)["published"] == {T.ROAD: 50}


def test_player_fails_clearly_without_subscribers(tmp_path, ros_domain):
    bag = write_bag(tmp_path / "b.mcap", 5)
    proc = _replay(bag, "--match-timeout", "0.5", "--domain-id", str(ros_domain()))
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1 and "fewer than 1 subscriber(s) on" in err and "/road" in err


def test_replay_errors_are_one_line(tmp_path, capsys):
    from suspension_sil.cli import main as cli
    bag = write_bag(tmp_path / "b.mcap", 5)
    assert cli(["replay", str(bag), "--topics", "/nope"]) == 2  # options the bag refutes: bad input
    assert cli(["replay", str(bag), "--clock", "100"]) == 2
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bag.read_bytes()[:-200])
    assert cli(["replay", str(cut)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and "/nope" in err[0] and "--exclude /clock" in err[1]
    assert "suspension-sil bag recover" in err[2]


# ---------------------------------------------------------------- round trip through a fresh graph

ROUND_TRIP = 0.5


@pytest.fixture(scope="module")
def round_trip(recorded, tmp_path_factory, ros_domain):
    """The recorded run's /road replayed, following the fresh plant's /clock, in place of the road
    generator of a fresh graph on the bag's own parameter set, recorded again."""
    from suspension_config.recorded_run import run_metadata
    from suspension_ros.launch import graph_plan, launch
    out = tmp_path_factory.mktemp("round_trip")
    (out / "params.yaml").write_text(run_metadata(recorded["bag"])["parameters"])
    meta = run_metadata(recorded["bag"])
    plan = [s for s in graph_plan(meta["controller"], ROUND_TRIP, out / "params.yaml", out / "run.mcap")
            if s.fqn != "/road_generator"]
    domain = ros_domain()
    # the player stands in for the road generator: same name, so the recorder takes its final status
    player = _replay(recorded["bag"], "--topics", T.ROAD, "--follow-clock", "--duration", repr(ROUND_TRIP),
                     "--subscribers", "2", "--domain-id", str(domain), "--json",
                     "--ros-args", "-r", "__node:=road_generator")
    try:
        launch(plan, str(out), domain, composed=True, timeout=120)
        played, err = player.communicate(timeout=30)
    finally:
        player.kill()
        player.wait()
    assert player.returncode == 0, err
    return {"bag": out / "run.mcap", "played": json.loads(played)}


def _by_tick(bag, topics):
    out = {}
    for m in read_messages(bag, topics):
        stamp = m.message.clock if m.topic == T.CLOCK else m.message.header.stamp
        out.setdefault(m.topic, {})[T.stamp_tick(stamp, DT_NS)] = m.message
    return out


def _same(a, b):
    """Decoded messages equal, NaN fields (unused JointState entries) equal to NaN: repr gives every
    float exactly, nan as nan."""
    return a == b or repr(a) == repr(b)


def test_round_trip_replays_every_road_sample(recorded, round_trip):
    first = _by_tick(recorded["bag"], [T.ROAD])[T.ROAD]
    again = _by_tick(round_trip["bag"], [T.ROAD])[T.ROAD]
    n = int(round(ROUND_TRIP * 1000))
    assert set(range(n + 1)) <= set(again)
    assert round_trip["played"]["published"][T.ROAD] == len(again)  # what it says it published arrived
    assert all(again[k] == first[k] for k in again)


def test_round_trip_graph_records_the_same_run(recorded, round_trip):
    topics = [t.name for t in T.topics() if t.per_tick and t.name != T.ROAD]
    first, again = _by_tick(recorded["bag"], topics), _by_tick(round_trip["bag"], topics)
    n = int(round(ROUND_TRIP * 1000))
    for topic in topics:
        assert sorted(again[topic]) == list(range(n + 1)), topic
        assert all(_same(again[topic][k], first[topic][k]) for k in range(n + 1)), topic
    assert "road_generator" in read_metadata(round_trip["bag"])["suspension_sil"]["nodes"]
