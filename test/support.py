"""What the tests share (no tests here): ROS domain ids, waiting on a condition, process checks,
the presets, and bags (a small real recording, message counts, recovery, copies).

Imported as `from support import ...`: pytest puts test/ on the path (pyproject's `pythonpath`).
"""

import fcntl
import itertools
import os
import tempfile
import threading
import time
import warnings
from pathlib import Path

from suspension_config.loader import ConfigWarning, load_config
from suspension_ros.launch import FREE_DOMAINS

# ---------------------------------------------------------------- ROS domains

# one after another from a start of this session's own, each held (a lock file) until the session
# ends: the graphs of a session never share a domain, nor with another session on the machine
# (localhost discovery sees its graphs too: a second worktree's tests, a CI run beside yours)
_domains = itertools.count(os.getpid() * 3)
_held = []


def domain_lock(domain_id):
    """The lock file a test session holds while ROS domain `domain_id` is its own."""
    return os.path.join(tempfile.gettempdir(), f"suspension-sil-test-domain-{domain_id}.lock")


def domain():
    """A ROS domain id (1..101) no other graph of this test session, or of another one on this
    machine, runs in. Tests take it through conftest's `ros_domain` fixture, which makes them
    graph tests."""
    for _ in range(FREE_DOMAINS):
        candidate = 1 + next(_domains) % FREE_DOMAINS
        lock = open(domain_lock(candidate), "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released when this process ends
        except BlockingIOError:
            lock.close()
            continue
        _held.append(lock)
        return candidate
    raise RuntimeError(f"every ROS domain 1..{FREE_DOMAINS} is held by test sessions on this machine "
                       f"(lock files {domain_lock('N')})")


# ---------------------------------------------------------------- DDS as the reference of CDR bytes

def received_over_dds(messages, domain_id):
    """[bytes] a raw DDS subscription takes for each message, published on a topic of its own (the
    reference of the bytes the graph writes itself)."""
    import rclpy
    rclpy.init(domain_id=domain_id)
    try:
        node = rclpy.create_node("cdr_reference")
        got = {}
        for i, msg in enumerate(messages):
            node.create_subscription(type(msg), f"/cdr_{i}", lambda data, i=i: got.setdefault(i, data), 10, raw=True)
        pubs = [node.create_publisher(type(msg), f"/cdr_{i}", 10) for i, msg in enumerate(messages)]
        deadline = time.monotonic() + 30
        while len(got) < len(messages) and time.monotonic() < deadline:
            for i, (pub, msg) in enumerate(zip(pubs, messages)):
                if i not in got and pub.get_subscription_count():
                    pub.publish(msg)
            rclpy.spin_once(node, timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.shutdown()
    assert len(got) == len(messages), "some messages never arrived over DDS"
    return [got[i] for i in range(len(messages))]


# ---------------------------------------------------------------- waiting


class WaitTimeout(AssertionError):
    """What `wait_for` raises: a caller that may wait again catches it."""


def wait_for(predicate, timeout, what, interval=0.01):
    """Poll `predicate()` until it gives something true and return that; after `timeout` [s] fail
    naming `what` was waited for (a string, or a callable giving one then, e.g. with the last
    value seen)."""
    end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > end:
            raise WaitTimeout(f"waited {timeout:g} s for {what() if callable(what) else what}")
        time.sleep(interval)


def holds(predicate, duration, what, interval=0.01):
    """Check `predicate()` stays true for `duration` [s] (something that must not happen does
    not), failing naming `what` the moment it is false."""
    end = time.monotonic() + duration
    while time.monotonic() < end:
        assert predicate(), f"{what}: broken within {duration:g} s"
        time.sleep(interval)


# ---------------------------------------------------------------- processes


def _stat(pid):
    """The fields of /proc/<pid>/stat after the command name, from the state on. The name is in
    parentheses and may hold spaces and parentheses itself: it ends at the last ')'."""
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()


def alive(pid):
    """The process runs (it exists and is not a zombie)."""
    try:
        return _stat(pid)[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def processes():
    """{pid: (parent pid, argv)} of every process."""
    table = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            ppid = int(_stat(d)[1])
            with open(f"/proc/{d}/cmdline", "rb") as f:
                argv = [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
        except (OSError, ValueError, IndexError):
            continue
        table[int(d)] = (ppid, argv)
    return table


def descendants(root):
    """{pid: argv} of the live descendants of process `root`."""
    table = processes()
    found, frontier = {}, {root}
    while frontier:
        frontier = {p for p, (pp, _) in table.items() if pp in frontier and p not in found}
        found.update({p: table[p][1] for p in frontier})
    return found


def processes_mentioning(text):
    """PIDs of the processes with `text` in an argument of their command line."""
    return [pid for pid, (_, argv) in processes().items() if any(text in a for a in argv)]


def _inet_address(hex_address):
    """'127.0.0.1:7412' or '[::]:7400' from /proc/net/{udp,tcp}[6]'s local address field (the
    address in host byte order per 32-bit word, the port big-endian hex)."""
    import ipaddress
    import socket
    import struct
    address, port = hex_address.split(":")
    raw = b"".join(struct.pack("=I", int(address[i:i + 8], 16)) for i in range(0, len(address), 8))
    ip = socket.inet_ntop(socket.AF_INET if len(raw) == 4 else socket.AF_INET6, raw)
    return f"{ip}:{int(port, 16)}" if ipaddress.ip_address(ip).version == 4 else f"[{ip}]:{int(port, 16)}"


def open_files(pid):
    """What each of process `pid`'s open file descriptors points at (/proc/<pid>/fd), skipping one
    the process closes while it is read: a running node opens and closes files meanwhile."""
    targets = []
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            targets.append(os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
    return targets


def sockets(pid):
    """[(kind, local address)] of every socket process `pid` holds open: kind "udp", "udp6", "tcp",
    "tcp6" with the address as 'ip:port', "unix" with its path ('' when unnamed), "netlink", "raw",
    "raw6", "packet" with the socket's inode, and "unbound" with its inode for a socket in none of
    these tables: the kernel lists an inet socket once it is bound (or connected), so one it does not
    list has no address and receives nothing. Read from /proc/<pid>/fd and the tables of the
    process's own network namespace (/proc/<pid>/net/...)."""
    inodes = {target[8:-1] for target in open_files(pid) if target.startswith("socket:[")}
    # the inode's column in each table, and how a row gives the address reported
    tables = {"udp": (9, lambda r: _inet_address(r[1])), "udp6": (9, lambda r: _inet_address(r[1])),
              "tcp": (9, lambda r: _inet_address(r[1])), "tcp6": (9, lambda r: _inet_address(r[1])),
              "unix": (6, lambda r: r[7] if len(r) > 7 else ""), "netlink": (9, lambda r: r[9]),
              "raw": (9, lambda r: r[9]), "raw6": (9, lambda r: r[9]), "packet": (8, lambda r: r[8])}
    found = []
    for kind, (column, address) in tables.items():
        try:
            with open(f"/proc/{pid}/net/{kind}") as f:
                rows = [line.split() for line in f.readlines()[1:]]
        except FileNotFoundError:  # a protocol this kernel lacks
            continue
        for row in rows:
            if len(row) > column and row[column] in inodes:
                inodes.discard(row[column])
                found.append((kind, address(row)))
    return found + [("unbound", inode) for inode in sorted(inodes)]


# ---------------------------------------------------------------- presets


def preset_config(name="paper", sets=()):
    """A preset's configuration through the project's loader, `sets` as `--set` takes them (the
    paper preset's known precharge warning silenced)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_config(name, sets=sets)


#: a 1 s run whose passive twin, and only it, reaches an impossible state after the warm-up: a bump
#: at 0.6 s drives its struts onto their bump stops, which this overlay, applied to the passive twin
#: alone, makes so stiff (1e15 N/m) that RK4 at the plant's step blows up (t = 0.839 s); the active
#: car, with the preset's bump stops, rides it out. The stiffness does not move the initial state.
BUMP_ROAD = ["road_generator.kind=event", "road_generator.event=bump", "road_generator.event_height=0.2",
             "road_generator.event_start=0.6"]
PASSIVE_ONLY = ["bump_stop.stiffness=1.0e+15"]


def preset(name="paper", **overrides):
    """A preset's shared ("/**") parameters as a flat dict, with overrides given as keyword
    arguments with "__" for "." (hysteresis__mu1=1.0)."""
    shared = dict(preset_config(name).shared)
    for key, value in overrides.items():
        dotted = key.replace("__", ".")
        assert dotted in shared, dotted
        shared[dotted] = value
    return shared


# ---------------------------------------------------------------- bags

#: a real recording of `suspension-sil run` (80 ms, paper preset; test/data/README.md says how it
#: was made), for the tests that read a bag without starting nodes: only read, never written
SMALL_RUN = Path(__file__).resolve().parent / "data" / "run.mcap"


def topic_counts(path, allow_truncated=False):
    """{topic: number of messages} of a bag, every message decoded."""
    from suspension_bag import read_messages
    counts = {}
    for m in read_messages(path, allow_truncated=allow_truncated):
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return counts


def recover_with_cli(path, capsys):
    """`suspension-sil bag recover PATH`, in-process: the per-topic message counts of the bag it
    wrote beside PATH, after checking it named that file and the file is complete and indexed."""
    from suspension_sil.cli import main as cli
    assert cli(["bag", "recover", str(path)]) == 0
    fixed = path.with_name(f"{path.stem}.recovered.mcap")
    assert str(fixed) in capsys.readouterr().out
    return indexed_counts(fixed)


def indexed_counts(path):
    """The per-topic message counts of the bag at `path`, after checking it is complete and indexed
    (a summary, chunk indexes with message indexes) with statistics that agree with a full read."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.chunk_indexes
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
    stated = {summary.channels[c].topic: k for c, k in summary.statistics.channel_message_counts.items() if k}
    read = topic_counts(path)
    assert read == stated
    return read


def copy_bag(source, path, metadata=None, keep=lambda m: True, topics=None):
    """A copy of the bag `source` at `path`: its `topics` (default all), every message `keep(m)`
    accepts (a RawBagMessage), our metadata record updated with `metadata` {key: value or None to
    drop it}."""
    from suspension_bag import BagWriter, read_metadata, read_raw
    own = dict(read_metadata(source)["suspension_sil"])
    for key, value in (metadata or {}).items():
        own.pop(key) if value is None else own.__setitem__(key, value)
    from suspension_bag.read import topic_metadata
    with BagWriter(path, own) as bag:
        for name, meta in topic_metadata(source).items():   # every topic, those without a message too
            if topics is None or name in topics:
                bag.add_topic(name, meta["type"])
        for m in read_raw(source, topics):
            if keep(m):
                bag.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
    return path


# ---------------------------------------------------------------- a test's own node in a graph

class Probe:
    """An rclpy node of the test in the graph's domain (own context, no signal handlers):
    follows /clock and calls parameter services."""

    def __init__(self, domain):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        from suspension_ros import topics as T
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("fault_probe", context=self.context)
        self.sim = -1.0
        self.node.create_subscription(Clock, T.CLOCK, self._on_clock,
                                      QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on_clock(self, msg):
        self.sim = max(self.sim, msg.clock.sec + 1e-9 * msg.clock.nanosec)

    def _spin(self):
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def wait_sim(self, t, timeout=90.0, proc=None):
        """Wait until the graph's /clock has passed `t`; returns the sim time seen. Fails early
        if `proc` (the launcher) ends or the probe is closed."""
        def reached():
            if self._stop.is_set():
                raise AssertionError(f"the probe was closed before /clock reached {t} s (at {self.sim})")
            if proc is not None and proc.poll() is not None:
                raise AssertionError(f"the launcher ended (code {proc.returncode}) before /clock reached {t} s:\n"
                                     + proc.stderr.read())
            return self.sim >= t
        wait_for(reached, timeout, lambda: f"/clock to reach {t} s (at {self.sim})", interval=0.002)
        return self.sim

    def wait_stamp(self, topic, msg_type, t, timeout=90.0):
        """Wait until a message on `topic` (stamped, of `msg_type`) stamped `t` [s] or later has
        come; returns its stamp [s]. Best effort: the probe never holds a publisher back."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        latest = [-1.0]

        def on_message(msg):
            latest[0] = max(latest[0], msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

        # kept until the probe closes: destroyed here it could be in the spinning thread's wait
        self.node.create_subscription(msg_type, topic, on_message,
                                      QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        wait_for(lambda: latest[0] >= t, timeout, lambda: f"{topic} stamped {t} s (at {latest[0]})", interval=0.002)
        return latest[0]

    def set_parameters(self, node, values, timeout=20.0):
        """SetParameters on `node` (fully qualified name): the list of SetParametersResult."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.node, node)
        assert client.wait_for_services(timeout_sec=timeout), f"no parameter services of {node}"
        done = threading.Event()
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        future.add_done_callback(lambda _: done.set())
        assert done.wait(timeout), f"no answer from {node}/set_parameters"
        return future.result().results

    def close(self):
        import rclpy
        self._stop.set()
        self._thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def in_thread(fn):
    """Run fn on a thread; returns a dict that gets 'result' or 'error'."""
    box = {}

    def target():
        try:
            box["result"] = fn()
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            box["error"] = exc

    box["thread"] = threading.Thread(target=target, daemon=True)
    box["thread"].start()
    return box


def joined(box, timeout=60):
    box["thread"].join(timeout)
    if "error" in box:
        raise box["error"]
    assert "result" in box, "the helper thread did not finish"
    return box["result"]
