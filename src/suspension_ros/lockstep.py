"""When the plant steps tick k, and with which commands: the lockstep gate (plain Python, no ROS;
the plant node feeds it its inputs and the steady-clock time `now`, and steps the plant when it
says so).

Lockstep (default): tick k steps when the gate holds (1) the command stamped t_k of every corner
of the selected set whose node is not lost, (2) road sample k+1, (3) an acknowledgement from the
recorder of tick k - recorder_lag or later, (4) the commands of every standby set up to tick
k - standby_lag (so a standby drops nothing and stays deterministic): the graph's own standby
sets from tick 0, which waits for their commands too (`standby_from_start`, the default); a set
that joined the running graph, or any with `standby_from_start` off, only once it has sent a
command for every corner (one started unconfigured costs nothing); a set with a lost node not.
Nothing is decided by the wall clock: slow is waited for, however slow. A node is lost only on
evidence (`lose`: the launcher saw its process exit, it left the graph, its lifecycle left the
active state); its corner holds its last command, and after `missing_ticks_passive` ticks its
valve is closed (u = 0), until it speaks again (`CommandSelector`). A swap (`swap_at` or
`controller_set`) is pending until the commands of its tick are applied; that tick also waits for
the new set's commands, and a scheduled swap is checked then (refused ones are in the status,
`swap_refusals`). The run ends once tick n is stepped, its commands are in and the recorder has
acknowledged tick n. `input_timeout` (off by default) fails a run whose road or recorder has
been silent that long, for graphs run without the launcher's evidence.

Real time (`realtime`): tick 0 waits for its commands up to `startup_timeout` [s]; then tick k is
due at wall time start + (k + 1) dt on the steady clock (stepped from half a period before), with
the latest commands; the gate counts each tick's lateness (jitter) and deadline misses, and waits
for nothing but the road; the run's end waits up to `command_timeout` [s] for the last commands.
A corner whose latest command is older than `command_stale_time` is passive.

The gate's answer for the current tick, `ready(now)`, is one of `Ready`, `Hold` (step without the
commands of some corners: real time's tick 0 waited its timeout), `Waiting` (what it still waits
for) or `Done` (the run is over).
"""

import math
from dataclasses import dataclass

import numpy as np

#: what a tick waits for from the graph's other nodes: silent for `input_timeout` (if set), the run fails
INPUTS = ("road", "recorder")


class Lateness:
    """|lateness| [s] of the paced ticks, in constant time and memory however long the run: their
    count, sum and maximum, and a histogram of bins 1 % wide from 1 us to 1000 s (the periodic
    status reads it each second; a percentile of every tick so far took 0.27 ms at 20 000 ticks,
    in proportion to the ticks). `p99` is the nearest-rank 99th percentile to the bin: at most
    1 % above it (and never above the maximum)."""

    FLOOR_S = 1e-6
    GROWTH = 1.01
    LOG_GROWTH = math.log(GROWTH)
    BINS = int(math.log(1e9) / LOG_GROWTH) + 2

    def __init__(self):
        self.count, self.total, self.max = 0, 0.0, 0.0
        self.bins = np.zeros(self.BINS, dtype=np.int64)

    def add(self, value):
        self.count += 1
        self.total += value
        self.max = max(self.max, value)
        ratio = value / self.FLOOR_S
        self.bins[min(int(math.log(ratio) / self.LOG_GROWTH) + 1, self.BINS - 1) if ratio > 1.0 else 0] += 1

    def p99(self):
        """Upper edge of the bin holding the ceil(0.99 count)-th smallest value [s]."""
        rank = math.ceil(0.99 * self.count)
        b = int(np.searchsorted(np.cumsum(self.bins), rank))
        return min(self.FLOOR_S * self.GROWTH ** b, self.max)


@dataclass(frozen=True)
class Ready:
    """Step the tick now: everything it waits for is there."""


@dataclass(frozen=True)
class Hold:
    """Step the tick now without the commands of `corners` ((set index, corner index), ...): real
    time's tick 0 has waited its timeout, and the selector holds or closes their valves."""

    corners: tuple


@dataclass(frozen=True)
class Waiting:
    """The tick waits: `on` names what for, in order, among road, recorder, commands
    (those of `corners`, (set index, corner index) pairs), standby and wall clock."""

    on: tuple
    corners: tuple = ()


@dataclass(frozen=True)
class Done:
    """Tick n is stepped and nothing more is waited for: the run is over."""


class Lockstep:
    """The tick gate of a run of n ticks of dt [s]. selector: the CommandSelector of the graph's
    controller sets; schedule: [(tick, set name)]
    of scheduled swaps (`command_selector.swap_ticks`); recorder_lag: ticks the recorder may lag
    behind (None or 0: not waited for); now: steady time [s] the inputs' silence counts from. The
    timeouts [s] are attributes the node keeps current (startup_timeout and command_timeout count
    in real time only, input_timeout when above 0)."""

    def __init__(self, n, dt, selector, schedule=(), realtime=False, recorder_lag=None,
                 startup_timeout=30.0, command_timeout=0.5, input_timeout=0.0, now=0.0):
        self.n, self.dt, self.selector = n, dt, selector
        self.schedule = list(schedule)
        self.realtime = realtime
        self.recorder_lag = None if realtime else recorder_lag
        self.startup_timeout, self.command_timeout, self.input_timeout = startup_timeout, command_timeout, input_timeout
        self.k = 0
        self.started = False
        self.road = {}
        self.acked = -1
        self.timed_out = False  # real time's tick 0 has waited its timeout: it no longer waits for commands
        self.wait_since = self.input_since = now
        self.wall_start = self.wall_end = None
        self.lateness = Lateness()
        self.deadline_misses = 0

    # ---------------------------------------------------------------- inputs
    def road_sample(self, k, heights, now):
        self.road[k] = heights
        self.input_since = now

    def recorder_ack(self, k, now):
        self.acked = max(self.acked, k)
        self.input_since = now

    def command(self, j, i, k, flow, now):
        """Valve command `flow` of corner i of set j stamped tick k, received at `now`."""
        self.selector.receive(j, i, k, flow, now, self.k)

    def lose(self, j, i):
        """The node of corner i of set j is lost (evidence, never a guess): not waited for."""
        self.selector.lose(j, i, self.k)

    def heard(self, now):
        """The inputs' silence counts from `now` (the graph is discovered)."""
        self.input_since = now

    # ---------------------------------------------------------------- the tick
    def ready(self, now):
        """Ready, Hold, Waiting or Done for the current tick at steady time `now`; before the
        start, Ready once road sample 0 is there (the plant's initial state needs it)."""
        k, sel = self.k, self.selector
        if not self.started:
            return Ready() if 0 in self.road else Waiting(("road",))
        if k >= self.n:
            return self._end(now)
        on = [] if k + 1 in self.road else ["road"]
        if self.recorder_lag and self.acked < k - self.recorder_lag:
            on.append("recorder")
        missing = tuple(sel.missing_corners(k)) if not self.realtime or k == 0 else ()
        waited = bool(missing) and not self.timed_out
        if waited:
            on.append("commands")
        if not self.realtime and sel.lagging_standby(k):
            on.append("standby")
        if self.realtime and k > 0 and now < self.wall_start + (k + 1) * self.dt - 0.5 * self.dt:
            on.append("wall clock")
        if on:
            return Waiting(tuple(on), missing if waited else ())
        return Hold(missing) if missing else Ready()

    def _end(self, now):
        on, missing = [], tuple(self.selector.missing_corners(self.k))
        # real time waits for the last commands up to command_timeout, as the timer would
        if self.realtime and now - self.wait_since >= self.command_timeout:
            missing = ()
        if missing:
            on.append("commands")
        if self.recorder_lag and self.acked < self.n:
            on.append("recorder")
        return Waiting(tuple(on), missing) if on else Done()

    def expire(self, now):
        """Real time: past `startup_timeout` at tick 0 (at steady time `now`; the node asks
        periodically) the tick no longer waits for commands. Lockstep never gives up on a node."""
        if self.realtime and self.started and now - self.wait_since > self.timeout:
            self.timed_out = True

    @property
    def timeout(self):
        """How long [s] the current tick waits for commands in real time: startup_timeout at tick 0."""
        return self.startup_timeout if self.k == 0 else self.command_timeout

    def silent(self, now, verdict=None):
        """What input of INPUTS the current tick has waited for longer than `input_timeout` (when
        above 0) since the last one came (a description for the message), or None. verdict: the
        tick's `ready(now)` if the caller has it."""
        verdict = self.ready(now) if verdict is None else verdict
        if not self.input_timeout or not isinstance(verdict, Waiting) or now - self.input_since <= self.input_timeout:
            return None
        inputs = [on for on in verdict.on if on in INPUTS]
        return self.describe(inputs[0]) if inputs else None

    def describe(self, what):
        """What a Waiting's `on` entry means at the current tick, in words."""
        k = self.k
        if what == "road":
            return f"road sample {k + 1 if self.started else 0} (is road_generator running?)"
        if what == "recorder":
            tick = self.n if k >= self.n else k - self.recorder_lag
            return f"recorder acknowledgement of t = {tick * self.dt:.4f} s (is metrics running?)"
        return what

    def start(self, now):
        """Tick 0's outputs (from road sample 0) go out: the tick waits from `now`. Returns the
        scheduled swaps of tick 0 refused at once."""
        self.started = True
        self.wall_start = self.wait_since = now
        return self._scheduled()

    def take(self, now):
        """(TickCommands of the current tick at `now`, road sample k+1 it steps to)."""
        if self.realtime and self.k > 0:
            late = now - (self.wall_start + (self.k + 1) * self.dt)
            self.lateness.add(abs(late))
            if late > self.dt:
                self.deadline_misses += 1
        commands = self.selector.apply(self.k, now)
        return commands, self.road[self.k + 1]

    def stepped(self, now):
        """The current tick is stepped at `now`: the next one waits from then. Returns its
        scheduled swaps refused at once."""
        self.road.pop(self.k, None)
        self.k += 1
        self.timed_out = False
        self.wait_since = now
        if self.realtime and self.k == 1:  # tick 0 waited for its commands: paced from here on
            self.wall_start = now - self.dt
        return self._scheduled()

    def _scheduled(self):
        # pending before the tick's outputs go out: lockstep then waits for the new set's commands
        # of it, and the swap is checked when they are applied
        refused = []
        while self.schedule and self.schedule[0][0] <= self.k:
            refusal = self.selector.swap(self.schedule.pop(0)[1], self.k, scheduled=True)
            refused += [refusal] if refusal else []
        return tuple(refused)

    def end(self, now):
        self.wall_end = now

    def timing(self, now):
        """Wall time, real-time factor and (real time) jitter and deadline misses, for the status."""
        values = {}
        if self.wall_start is not None:
            wall = (self.wall_end or now) - self.wall_start
            values.update(wall_time_s=wall, real_time_factor=(self.k * self.dt / wall) if wall > 0 else None)
        j = self.lateness
        if self.realtime and j.count:
            values.update(jitter_mean_s=j.total / j.count, jitter_p99_s=j.p99(), jitter_max_s=j.max,
                          deadline_misses=self.deadline_misses)
        return values
