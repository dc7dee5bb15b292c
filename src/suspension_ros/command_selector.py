"""Which valve commands the plant applies at each tick: selection among controller sets, swaps
at a tick boundary, and the watchdog (plain Python, no ROS; the plant node feeds it, the lockstep
gate asks it what a tick still waits for).

Every controller set (the set under test and its hot standbys) sends one command per corner per
tick; the selector keeps the latest of each and applies, at tick k, the selected set's:

* lockstep: the command stamped k, waited for however long it takes while its node lives. A
  corner whose node is lost (`lose`: the evidence the plant receives) is held (its last command)
  for `missing_ticks_passive` ticks, then passive (valve closed) until it speaks again, with a
  command of a tick after the one it was lost at (so a dead node's last messages, still in
  flight, do not bring it back);
* real time: the latest command, passive when it is older than `stale_time` [s] (steady clock);
* both: a NaN or infinite command, or one beyond `plausible_factor` x u_max, closes the valve for
  that tick (a command above u_max only saturates in the valve, which the plant counts).

Each outage is a fault interval {corner, kind, start, end} (kind held, passive, invalid or
implausible; start and end are the sim times of its first and last tick). A swap to another set
applies from a tick on as a whole: it is pending from the moment it is asked for until that
tick's commands are applied, and in lockstep that tick waits for the new set's commands stamped
with it, so no tick mixes two sets or has none; its `gap_s` is how much older than the tick the
new set's oldest applied command is (0 in lockstep; at most a period in real time when the
standby keeps up). A scheduled swap is checked when its tick is applied (the new set has had its
chance to send that tick's commands); a refused one is kept in `refusals`. One swap at a time: a
second one while one is pending is refused.

In lockstep with `standby_from_start`, tick 0 waits for the commands of every standby set the
selector starts with (the graph's own, started with it), so each has spoken before the run goes
on and is waited for from then on, the same ticks every run. Otherwise, and for a set that joins
while the graph runs, a standby set is not waited for until it has sent a command for every
corner (a set started unconfigured, to be activated later, costs nothing). It is not waited for
while one of its nodes is lost (a set retired through its lifecycle, a killed one), and otherwise
only when it falls more than `standby_lag` ticks behind.
"""

import math
from dataclasses import dataclass

from suspension_plant.corners import CORNERS

N = len(CORNERS)


@dataclass(frozen=True)
class TickCommands:
    """What `CommandSelector.apply` decided for one tick: u, the valve flows (fr, fl, rl, rr)
    [m^3/s] held over [t_k, t_k+1]; swap, the swap event that took effect at this tick (None if
    none); fault_changes, (("opened" | "closed", interval), ...) of this tick, the interval a
    dict as in `faults`; refusals, the scheduled swaps refused at this tick (dicts as in
    `refusals`)."""

    u: tuple
    swap: dict | None = None
    fault_changes: tuple = ()
    refusals: tuple = ()


class CommandSelector:
    """The commands of `sets` (names, the first is the set under test) for the plant.

    dt: control period [s]; u_max: valve saturation [m^3/s]; the watchdog settings are attributes
    (`missing_ticks_passive`, `stale_time`, `plausible_factor`, `standby_lag`) the node keeps
    current; standby_from_start: lockstep's tick 0 waits for the standby sets of `sets` too."""

    def __init__(self, sets, selected, dt, u_max, realtime=False, missing_ticks_passive=5, stale_time=0.05,
                 plausible_factor=10.0, standby_lag=20, standby_from_start=False):
        self.sets = list(sets)
        self.selected = self.index(selected)
        self.dt, self.u_max, self.realtime = dt, u_max, realtime
        self.missing_ticks_passive, self.stale_time = missing_ticks_passive, stale_time
        self.plausible_factor, self.standby_lag = plausible_factor, standby_lag
        size = len(self.sets)
        self.tick = [[-1] * N for _ in range(size)]
        self.flow = [[0.0] * N for _ in range(size)]
        self.at = [[-math.inf] * N for _ in range(size)]
        self.stale = [j != self.selected for j in range(size)]  # a standby counts once it has spoken
        # tick 0 waits for these (not for a set that joins later): from then on they are not stale
        self.from_start = [j for j in range(size) if j != self.selected] if standby_from_start and not realtime else []
        self.lost_at = [[None] * N for _ in range(size)]  # the tick a corner's node was lost at (None: it lives)
        self.received = {name: dict.fromkeys(CORNERS, 0) for name in self.sets}
        self.missing = [0] * N
        self.passive = [False] * N
        self.missed = [0] * N
        self.late = [0] * N
        self.open = [None] * N
        self.faults = []
        self.swaps = []
        self.refusals = []
        self.pending = None  # the swap asked for, applied with the next tick: {"to", "scheduled"}

    def add_set(self, name):
        """A controller set that joined the running graph, as a standby: not waited for until it
        has sent a command for every corner. Returns its index."""
        if name in self.sets:
            raise ValueError(f"controller set {name!r} is in the graph already")
        self.sets.append(name)
        self.tick.append([-1] * N)
        self.flow.append([0.0] * N)
        self.at.append([-math.inf] * N)
        self.stale.append(True)
        self.lost_at.append([None] * N)
        self.received[name] = dict.fromkeys(CORNERS, 0)
        return len(self.sets) - 1

    def index(self, name):
        try:
            return self.sets.index(name)
        except ValueError:
            raise ValueError(f"no controller set {name!r} in the graph; sets: {', '.join(self.sets)}") from None

    @property
    def selected_name(self):
        return self.sets[self.selected]

    # ---------------------------------------------------------------- inputs
    def receive(self, j, i, k, flow, now, current_tick):
        """Command `flow` [m^3/s] stamped tick k from set j for corner i, received at steady time now."""
        self.received[self.sets[j]][CORNERS[i]] += 1
        if k > self.tick[j][i]:
            self.tick[j][i], self.flow[j][i], self.at[j][i] = k, flow, now
        if self.lost_at[j][i] is not None and k > self.lost_at[j][i]:
            self.lost_at[j][i] = None  # a tick it cannot have computed before it was lost: it is back
        if self.stale[j] and not self.is_lost(j) and self.oldest(j) >= current_tick - self.standby_lag:
            self.stale[j] = False
        if j != self.selected:
            return
        if k < current_tick:
            self.late[i] += 1
        if self.passive[i] and not self.realtime and self.lost_at[j][i] is None:  # waited for from now on
            self.passive[i] = False
            self.missing[i] = 0

    def lose(self, j, i, current_tick):
        """The node of corner i of set j is lost (its process exited, it left the graph or its
        lifecycle is no longer active) while tick `current_tick` is waited for: lockstep no longer
        waits for it, until a command of a later tick comes."""
        self.lost_at[j][i] = current_tick

    def is_lost(self, j, i=None):
        """Whether corner i of set j (any of its corners, i None) is lost."""
        return any(self.lost_at[j][c] is not None for c in (range(N) if i is None else (i,)))

    def oldest(self, j):
        """The oldest of set j's latest command ticks over its corners (-1: a corner never spoke)."""
        return min(self.tick[j])

    # ---------------------------------------------------------------- lockstep waiting
    def missing_corners(self, k):
        """Corners (set index, corner index) whose command stamped k lockstep still waits for:
        the selected set's corners that are not passive, and those of a set a swap is pending to
        (at tick 0, or if it has spoken for every corner), and at tick 0 the `from_start` sets,
        whose nodes are not lost."""
        sets = [self.selected] + (self.from_start if k == 0 else [])
        target = None if self.pending is None else self.pending["to"]
        # at tick 0 no set has spoken yet; later, a set that never spoke is not waited for (refused)
        if target is not None and target not in sets and (k == 0 or not self.stale[target]):
            sets.append(target)
        return [(j, i) for j in sets for i in range(N)
                if self.tick[j][i] != k and self.lost_at[j][i] is None and not (j == self.selected and self.passive[i])]

    def lagging_standby(self, k):
        """Standby sets (indices) more than standby_lag ticks behind tick k, with every node alive."""
        return [j for j in range(len(self.sets)) if j != self.selected and not self.stale[j]
                and not self.is_lost(j) and self.oldest(j) < k - self.standby_lag]


    # ---------------------------------------------------------------- swaps
    def refusal(self, name, k, now):
        """Why a swap to set `name` cannot be asked for at tick k (None: it can)."""
        if self.pending is not None:
            return self._pending_reason(k)
        try:
            j = self.index(name)
        except ValueError as exc:
            return str(exc)
        return self._unready(j, k, now)

    def _unready(self, j, k, now):
        """Why set j cannot be selected at tick k (None: it can)."""
        name = self.sets[j]
        if j == self.selected:
            return f"controller set {name!r} is selected already"
        if self.oldest(j) < 0:
            return f"controller set {name!r} has not sent a command for every corner yet (are its nodes active?)"
        if self.is_lost(j):
            lost = [CORNERS[i] for i in range(N) if self.is_lost(j, i)]
            return f"controller set {name!r} has lost the node of corner(s) {', '.join(lost)}"
        if self.stale[j] or self.oldest(j) < k - self.standby_lag:
            return f"controller set {name!r} lags {k - self.oldest(j)} ticks behind (more than standby_lag)"
        if self.realtime and now - min(self.at[j]) > self.stale_time:
            return f"controller set {name!r} sent no command for {now - min(self.at[j]):.3f} s"
        return None

    def swap(self, name, k, scheduled=False):
        """Ask for set `name` from tick k on (the first tick whose commands are not applied yet).
        A swap asked for at run time has been checked with `refusal` already (its answer is
        immediate); a `scheduled` one is checked when tick k is applied. Refused while another
        swap is pending: returns the refusal (kept in `refusals` too), else None."""
        j = self.index(name)
        if self.pending is not None:
            return self._refuse(name, k, self._pending_reason(k))
        self.pending = {"to": j, "scheduled": scheduled}
        return None

    def _pending_reason(self, k):
        return f"a swap to {self.sets[self.pending['to']]!r} is pending at tick {k}"

    def _refuse(self, name, k, reason):
        self.refusals.append({"t": k * self.dt, "tick": k, "to": name, "reason": reason})
        return self.refusals[-1]

    # ---------------------------------------------------------------- the tick
    def apply(self, k, now):
        """The TickCommands of tick k at steady time `now`: the pending swap taken (or refused)
        first, then each corner's command through the watchdog, with the fault bookkeeping."""
        event, refused = self._take_pending(k, now)
        j = self.selected
        u, changes = [], []
        for i in range(N):
            value, kind = self._corner(j, i, k, now)
            u.append(value)
            changes += self._track(i, kind, k)
        return TickCommands(tuple(u), event, tuple(changes), refused)

    def _take_pending(self, k, now):
        """(swap event of the pending swap if it applies at tick k or None, (its refusal,) or ())."""
        pending, self.pending = self.pending, None
        if pending is None:
            return None, ()
        j = pending["to"]
        reason = self._unready(j, k, now) if pending["scheduled"] else None
        if reason:
            return None, (self._refuse(self.sets[j], k, reason),)
        event = {"t": k * self.dt, "from": self.selected_name, "to": self.sets[j], "tick": k,
                 "gap_s": max(0, k - self.oldest(j)) * self.dt}
        self.swaps.append(event)
        self.selected = j
        self.missing = [0] * N
        self.passive = [False] * N
        return event, ()

    def _corner(self, j, i, k, now):
        """(applied flow, fault kind or None) of corner i at tick k from set j."""
        if self.tick[j][i] != k:
            self.missed[i] += 1
            if self.realtime:
                if now - self.at[j][i] > self.stale_time:
                    return 0.0, "passive"
            else:
                self.missing[i] += 1
                if self.passive[i] or self.missing[i] > self.missing_ticks_passive:
                    self.passive[i] = True
                    return 0.0, "passive"
                return self._checked(self.flow[j][i], "held")
        else:
            self.missing[i] = 0
        return self._checked(self.flow[j][i], None)

    def _checked(self, flow, kind):
        if not math.isfinite(flow):
            return 0.0, "invalid"
        if abs(flow) > self.plausible_factor * self.u_max:
            return 0.0, "implausible"
        return flow, kind

    def _track(self, i, kind, k):
        """Corner i's fault interval after tick k of fault `kind` (None: none): the changes."""
        t = k * self.dt
        current = self.open[i]
        changes = []
        if current is not None and current["kind"] != kind:
            changes.append(("closed", current))
            self.open[i] = current = None
        if kind is None:
            return changes
        if current is None:
            self.open[i] = {"corner": CORNERS[i], "kind": kind, "start": t, "end": t}
            self.faults.append(self.open[i])
            changes.append(("opened", self.open[i]))
        else:
            current["end"] = t
        return changes

    def open_faults(self):
        """The fault intervals still open, as 'corner kind since t' strings."""
        return [f"{f['corner']} {f['kind']} since t = {f['start']:.4f} s" for f in self.open if f is not None]

    def status(self):
        """The selector's part of the plant's status values."""
        return {"received": self.received, "faults": self.faults, "swaps": self.swaps,
                "swap_refusals": self.refusals, "controller_set": self.selected_name,
                "missed_commands": dict(zip(CORNERS, self.missed)), "late_commands": dict(zip(CORNERS, self.late))}


def parse_swap(text):
    """(t [s], set name) of one scheduled swap 'T:SET'; ValueError naming it."""
    t, sep, name = text.strip().partition(":")
    try:
        value = float(t)
    except ValueError:
        value = math.nan
    if not sep or not name.strip() or not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"swap {text.strip()!r}: expected T:SET with a finite T >= 0 [s], e.g. 2.0:adaptive")
    return value, name.strip()


def parse_swaps(text):
    """The (t [s], set name) of a ';'-separated list of 'T:SET' ('' gives none)."""
    return [parse_swap(part) for part in text.split(";") if part.strip()]


def swap_ticks(swaps, sets, dt, n):
    """The schedule [(tick, set name)] in tick order of swaps [(t [s], name)] in a run of n ticks
    of dt [s]; ValueError naming a swap to a set not in `sets`, one that would never apply (a
    swap at tick k applies from [t_k, t_k+1], so k < n) or two at one tick."""
    out = []
    for t, name in swaps:
        if name not in sets:
            raise ValueError(f"swap {t:g}:{name}: no controller set {name!r} (sets: {', '.join(sets)})")
        tick = int(round(t / dt))
        if tick >= n:
            raise ValueError(f"swap {t:g}:{name}: T must be before the end of the run ({n * dt:g} s)")
        out.append((tick, name))
    out.sort(key=lambda entry: entry[0])
    for (a, first), (b, second) in zip(out, out[1:]):
        if a == b:
            raise ValueError(f"swaps to {first} and {second} at one tick ({a * dt:g} s): one swap per tick")
    return out
