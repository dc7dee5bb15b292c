"""Real-time factor of the ROS 2 graph in lockstep (sim time / wall time of the plant, start-up
excluded), every node its own process and all nodes in one process; the start-up of each (the
call of the launcher to tick 0, warm numba cache) and, from the multi-process run, where a tick's
CPU goes: per node (sampled from /proc), and split into numerics, message building,
(de)serialisation (as the nodes do it: bytes built and read by `tick_cdr`; rclpy's message
objects for comparison), the recorder, and the rest (DDS, wake-ups, executors, callbacks) per
delivery.

    python bench/graph_speed.py [--duration 10] [--set control_rate_hz=500]

The last line reads `multi-process: X composed: Y`.
"""

import argparse
import os
import threading
import time

import numpy as np

from _common import graph_run, preset, rough_road
from suspension_plant import model as m
from suspension_ros import topics as T

CLK_TCK = os.sysconf("SC_CLK_TCK")


class CpuSampler:
    """CPU seconds of every descendant process of a pid, by node name, sampled every 0.1 s
    until `stop`, so that the start-up can be left out."""

    def __init__(self):
        self.samples = {}  # pid -> (node name, [(wall time [ns], CPU seconds)])
        self.stop = threading.Event()

    def __call__(self, parent):
        while not self.stop.is_set():
            for pid in _descendants(parent):
                seen = _cpu_and_name(pid)
                if seen is not None:
                    self.samples.setdefault(pid, (seen[0], []))[1].append((time.time_ns(), seen[1]))
            time.sleep(0.1)

    def until(self, since_ns):
        """CPU seconds of each node up to wall time `since_ns` (its last sample before; its start-up
        when `since_ns` is tick 0)."""
        totals = {}
        for name, series in self.samples.values():
            before = [cpu for t, cpu in series if t <= since_ns]
            totals[name] = totals.get(name, 0.0) + (before[-1] if before else 0.0)
        return totals

    def by_node(self, since_ns):
        """CPU seconds of each node from wall time `since_ns` to its last sample (a node idles at
        the end of the run)."""
        start = self.until(since_ns)
        totals = {}
        for name, series in self.samples.values():
            totals[name] = totals.get(name, 0.0) + series[-1][1]
        return {name: total - start[name] for name, total in totals.items()}


def _descendants(parent):
    children = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    found, todo = [], [parent]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _cpu_and_name(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = f.read().decode(errors="replace").split("\0")
    except OSError:
        return None
    remaps = dict(a.split(":=", 1) for a in argv if a.startswith(("__node:=", "__ns:=")))
    if "__node" not in remaps:
        return None  # not a node (the composed process is not sampled)
    name = remaps.get("__ns", "/").rstrip("/") + "/" + remaps["__node"]
    return name, (int(fields[11]) + int(fields[12])) / CLK_TCK


def _per_call(fn, repeat=2000):
    fn()
    start = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - start) / repeat


def _arguments(y):
    """The arguments of each per-tick message builder: outputs `y`, tick 7."""
    return {"odometry": (y, 7), "accel": (y, 7), "strut_state": (y, 1, 7), "plant_corners": (y, 7),
            "road": (y[:4], 7), "requested_force": (1.0, 2.0, 7), "valve_command": (3e-5, 7), "clock": (7,)}


def message_costs(dt):
    """{kind: (build, serialise, deserialise)} [s] per message of the per-tick messages (the plant's
    outputs with a real output vector, the controllers' requests and commands), as the graph's
    nodes do it (`tick_cdr`: the bytes are built directly, serialising is part of building; a
    reader reads the fields its node uses; plant_corners has none, only the recorder takes it) and,
    for comparison, as rclpy does (message constructor, serialize_message, deserialize_message)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from suspension_ros.tick_cdr import TickCdr
    dt_ns = int(round(dt * 1e9))
    msgs, cdr, y = T.Messages(dt_ns), TickCdr(dt_ns), np.linspace(0.1, 1.0, m.N_OUT)
    arguments = _arguments(y)
    graph, objects = {}, {}
    for kind, args in arguments.items():
        msg, data = getattr(msgs, kind)(*args), getattr(cdr, kind)(*args)
        read = cdr.reader(kind) if kind != "plant_corners" else None
        graph[kind] = (_per_call(lambda: getattr(cdr, kind)(*args)), 0.0, _per_call(lambda: read(data)) if read else 0.0)
        wire = serialize_message(msg)
        objects[kind] = (_per_call(lambda: getattr(msgs, kind)(*args)), _per_call(lambda: serialize_message(msg)),
                         _per_call(lambda: deserialize_message(wire, type(msg))))
    return graph, objects


#: the per-tick message kind (`tick_cdr` builder) by the end of its topic's name
KINDS = {"strut_state": "strut_state", "valve_command": "valve_command", "requested_force": "requested_force",
         "odom": "odometry", "accel": "accel", "road": "road", "corners": "plant_corners", "clock": "clock"}


def recorder_flush_period():
    """The recorder's default `flush_period` [s]."""
    from suspension_ros.nodes.metrics import Metrics
    return next(p.default for p in Metrics.LOCAL if p.key == "flush_period")


def bag_write_cost(dt, table, flush_period):
    """The recorder's bag writes (`BagWriter.write` of the bytes of each per-tick topic of `table`,
    a flush every `flush_period` of ticks), one second of ticks written to a file: ([s] per
    message, flushes included; [s] of each flush)."""
    import tempfile

    from suspension_bag.write import BagWriter
    from suspension_ros.tick_cdr import TickCdr
    cdr, y = TickCdr(int(round(dt * 1e9))), np.linspace(0.1, 1.0, m.N_OUT)
    arguments = _arguments(y)
    topics = [t for t in table if t.per_tick]
    data = []
    for t in topics:
        kind = KINDS[t.name.rsplit("/", 1)[-1]]
        data.append((t.name, getattr(cdr, kind)(*arguments[kind])))
    with tempfile.TemporaryDirectory() as tmp, BagWriter(os.path.join(tmp, "bag.mcap")) as bag:
        for t in topics:
            bag.add_topic(t.name, t.type)
        n, every = int(round(1.0 / dt)), max(1, int(round(flush_period / dt)))
        flushes = []
        start = time.perf_counter()
        for k in range(n):
            for name, payload in data:
                bag.write(name, payload, k)
            if (k + 1) % every == 0:
                flushed = time.perf_counter()
                bag.flush()
                flushes.append(time.perf_counter() - flushed)
        return (time.perf_counter() - start) / (n * len(data)), np.array(flushes)


def numerics_per_tick(duration, sets):
    """[s] of the core's numerics per tick: the closed loop of the sliding law and the passive
    car, batch, one scenario each (what the graph's plant, twin and controllers compute)."""
    from suspension_sil import simulate
    config = preset("paper", sets)[0]
    road = rough_road(config, duration, seed=1, power=1e-2)[None]
    simulate.run(config, "sliding", road[:, :11])  # compile (cached on disk)
    start = time.perf_counter()
    simulate.run(config, "sliding", road)
    simulate.run(config, "passive", road)
    return (time.perf_counter() - start) / (road.shape[1] - 1)


def breakdown(duration, sets):
    sampler = CpuSampler()
    report, _, first_clock_ns = graph_run(False, duration, sets, watch=sampler)
    sampler.stop.set()
    config = preset("paper", sets)[0]
    dt = 1.0 / config.shared["control_rate_hz"]
    n = int(round(duration / dt))
    nodes = sampler.by_node(first_clock_ns)  # tick 0 on: the start-up left out
    total = sum(nodes.values()) / n
    table = T.topics(report["nodes"])
    deliveries = sum(len(t.subscribers) for t in table if t.per_tick)
    messages = sum(1 for t in table if t.per_tick)
    decoded = sum(1 for t in table if t.per_tick for who in t.subscribers if who != "/metrics")  # raw bytes there
    costs, objects = message_costs(dt)
    mean = np.mean(list(costs.values()), axis=0)  # build, serialise, deserialise of a typical message
    numerics = numerics_per_tick(duration, sets)
    recorder = nodes.get("/metrics", 0.0) / n
    build, ser, de = messages * mean[0], messages * mean[1], decoded * mean[2]
    rest = total - recorder - numerics - build - ser - de
    print(f"CPU per tick from tick 0, multi-process, {1 / dt:.0f} Hz ({messages} per-tick messages, {deliveries} deliveries): "
          f"{1e6 * total:.0f} us")
    for name, seconds in sorted(nodes.items(), key=lambda kv: -kv[1]):
        print(f"  {name:28s} {1e6 * seconds / n:7.0f} us")
    print(f"  parts: numerics {1e6 * numerics:.0f} us, building messages {1e6 * build:.0f} us, serialising "
          f"{1e6 * ser:.0f} us, deserialising {1e6 * de:.0f} us ({decoded} decoded; the recorder keeps raw bytes), "
          f"recorder {1e6 * recorder:.0f} us, the rest {1e6 * rest:.0f} us "
          f"({1e6 * rest / deliveries:.0f} us per delivery: DDS, wake-up, executor, callback)")
    started = sampler.until(first_clock_ns)
    period = recorder_flush_period()
    write, flushes = bag_write_cost(dt, table, period)
    longer = bag_write_cost(dt, table, 0.05)[1]
    print(f"  the recorder's bag writes: {1e6 * write:.1f} us a message, flushes included "
          f"({1e6 * messages * write:.0f} us of its {1e6 * recorder:.0f} us a tick); a flush of {period:g} s of "
          f"messages {1e3 * flushes.mean():.2f} ms (max {1e3 * flushes.max():.2f}), of 0.05 s "
          f"{1e3 * longer.mean():.2f} ms (max {1e3 * longer.max():.2f})")
    print("  CPU to start, launch to tick 0 [s]: " + ", ".join(
        f"{name} {seconds:.2f}" for name, seconds in sorted(started.items(), key=lambda kv: -kv[1])))
    for what, table in (("the graph's bytes, tick_cdr", costs), ("rclpy objects", objects)):
        print(f"  per message [us] (build, serialise, deserialise), {what}: " + ", ".join(
            f"{kind} {1e6 * b:.1f}/{1e6 * s:.1f}/{1e6 * d:.1f}" for kind, (b, s, d) in table.items()))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default 10)")
    p.add_argument("--set", action="append", default=[], dest="sets", help="configuration override, e.g. control_rate_hz=500")
    args = p.parse_args(argv)
    breakdown(min(args.duration, 5.0), args.sets)
    x_report, x_start, _ = graph_run(False, args.duration, args.sets)
    y_report, y_start, _ = graph_run(True, args.duration, args.sets)
    print(f"start-up (launch to tick 0): multi-process {x_start:.1f} s, composed {y_start:.1f} s")
    print(f"multi-process: {x_report['real_time_factor']:.2f} composed: {y_report['real_time_factor']:.2f}")


if __name__ == "__main__":
    main()
