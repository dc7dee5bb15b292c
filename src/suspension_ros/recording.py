"""What the recorder (the `metrics` node) decides, plain Python (no ROS).

Flow control (lockstep, `Acknowledgements`): /metrics/ack (std_msgs/Header) carries the stamp of
the last tick that has been recorded on every plant and road topic; the plant does not run more
than `recorder_lag` ticks ahead of it, so no queue overflows and nothing is dropped. The passive
reference's /passive/body/accel is not acknowledged apart: the recorder steps it on each road
sample and writes it before that sample is acknowledged (none after its fault).

Live metrics (`LiveComfort`): Jc and Ja so far from /body/accel and /passive/body/accel.

End of run (`RunEnd`): when every node of the graph that is not gone (its process exited, it
left the graph: the launcher's /lost_nodes) has published its final status (its `published`
counts) and every topic holds at least what its publishers say they sent, the bag is closed and
the recorder exits 0 (or, as a last resort, `finish_timeout` after the active plant finished).

Metadata (`run_metadata`): the full parameter set, seed, command line, project version, the
injected faults and the ROS domain.
"""

import json
import math

import numpy as np


def acknowledged_topics(table):
    """The per-tick topics whose progress the recorder acknowledges: those of the plant and the
    road, which lockstep paces (the controllers' follow from them)."""
    return [t.name for t in table if t.per_tick and t.publisher in ("/plant", "/road_generator")]


class Acknowledgements:
    """The last tick recorded on each of `topics`; the recorder acknowledges the oldest of them,
    every `every` ticks as messages come (and whenever it is behind, on its timer)."""

    def __init__(self, topics, every):
        self.last = dict.fromkeys(topics, -1)
        self.every = every
        self.sent = -1

    def tick(self):
        """The last tick recorded on every topic (-1: none yet)."""
        return min(self.last.values()) if self.last else -1

    def recorded(self, topic, k):
        """Tick k of `topic` is in the bag; True if an acknowledgement is due now."""
        if k <= self.last[topic]:
            return False
        self.last[topic] = k
        due = self.sent + self.every
        return k >= due and self.tick() >= due

    def take(self):
        """The tick to acknowledge now, or None when it has been acknowledged already."""
        k = self.tick()
        if k <= self.sent:
            return None
        self.sent = k
        return k


class LiveComfort:
    """Jc and Ja so far of a run of n ticks of dt [s], from the accelerations (z_s'', theta'',
    phi'') of the active and the passive body, tick by tick; the first `warmup` [s] left out as
    `metrics.comfort` leaves them out of the final values. The sums of squares grow by the ticks
    that came since the last call: a call costs the same at the end of a long run as at its start
    (it runs on the executor of a real-time graph)."""

    def __init__(self, active, passive, n, dt, warmup):
        self.topics = (active, passive)
        self.acc = {name: np.full((n + 1, 3), np.nan) for name in self.topics}
        self.last = dict.fromkeys(self.topics, -1)
        self.n, self.dt, self.warmup = n, dt, warmup
        # tick k is trace sample k - 1; compute_metrics keeps samples i >= ceil(warmup / dt)
        self.start = int(math.ceil(warmup / dt - 1e-9)) + 1
        self._summed = self.start - 1  # the last tick in the sums
        self._squares = {name: np.zeros(2) for name in self.topics}  # heave, angular (hypot) squares

    def add(self, topic, k, accelerations):
        if 0 <= k <= self.n:
            self.acc[topic][k] = accelerations
            self.last[topic] = max(self.last[topic], k)

    def values(self):
        """(Jc, Ja, last tick both bodies have); NaN until the warm-up is over."""
        last = min(self.last.values())
        if last < self.start:
            return math.nan, math.nan, last
        if last > self._summed:
            for name in self.topics:
                rows = self.acc[name][self._summed + 1:last + 1]
                self._squares[name] += (np.sum(rows[:, 0] ** 2), np.sum(rows[:, 1] ** 2 + rows[:, 2] ** 2))
            self._summed = last
        (ha, aa), (hp, ap) = (self._squares[name] for name in self.topics)
        jc = math.sqrt(ha / hp) if hp > 0 else math.nan
        ja = math.sqrt(aa / ap) if ap > 0 else math.nan
        return jc, ja, last


class RunEnd:
    """When the recorder closes the bag: every other node of the graph (`others`) that is not
    `gone` has published its final status and every topic holds at least what its publishers say
    they sent, or `finish_timeout` after the active plant finished."""

    def __init__(self, others):
        self.others = list(others)
        self.statuses = {}
        self.plant_finished_at = None

    def status(self, name, status, now):
        """A node's (level, message, values) status, received at steady time `now`."""
        if name not in self.others:
            return
        self.statuses[name] = status
        if name == "/plant" and status[2].get("finished") and self.plant_finished_at is None:
            self.plant_finished_at = now

    def gone(self, name):
        """Node `name` is gone for good (its process exited, it left the graph): its final
        status will not come."""
        if name in self.others:
            self.others.remove(name)

    def expected(self):
        """{topic: messages its publishers say they sent} from their latest statuses."""
        out = {}
        for _, _, values in self.statuses.values():
            for topic, count in (values.get("published") or {}).items():
                out[topic] = out.get(topic, 0) + count
        return out

    def missing(self):
        """The nodes whose final status has not come."""
        return [n for n in self.others if not self.statuses.get(n, (0, "", {}))[2].get("finished")]

    def complete(self, counts):
        """Every final status is in and the bag's `counts` {topic: messages} hold what was sent."""
        return not self.missing() and all(counts.get(t, 0) >= c for t, c in self.expected().items())

    def timed_out(self, now, finish_timeout):
        return self.plant_finished_at is not None and now - self.plant_finished_at > finish_timeout


def project_version():
    try:
        from importlib.metadata import version
        return version("suspension-sil")
    except Exception:  # noqa: BLE001 - not installed: say so rather than fail a recording
        return "unknown"


def run_metadata(config, graph, domain_id, command_line, controller, mode, duration, faults):
    """The bag's `suspension_sil` metadata record at the start of a run (strings)."""
    return {"parameters": config.to_ros_yaml(), "seed": str(config.nodes["road_generator"]["seed"]),
            "command_line": command_line, "version": project_version(), "controller": controller, "mode": mode,
            "duration_s": repr(duration), "nodes": json.dumps(graph), "faults": faults, "domain_id": str(domain_id)}
