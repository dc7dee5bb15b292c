"""The plant's run tick by tick (plain Python, no ROS): the car is stepped when the lockstep gate
says so, with the commands the selector applies; the plant node feeds the gate its inputs, asks
`PlantRun.ticks` what happens and publishes it. Tested without rclpy (test_plant_run).
"""

from dataclasses import dataclass

import numpy as np

from suspension_controller.closed_loop import closed_loop_equilibrium
from suspension_params import BOOL, FLOAT, INT, STR, Param
from suspension_plant import parameters as P
from suspension_plant.plant import Plant, PlantFault

from .command_selector import TickCommands
from .lockstep import Done, Waiting

#: how often [s] of one tick's wait the plant says what it waits for (lockstep waits for a live
#: node however long it takes: this is how a stuck run shows why)
WAIT_SAY_S = 10.0
#: parameters settable at run time -> (the plant node's object, its attribute) they set
LIVE = {"command_timeout": ("gate", "command_timeout"), "input_timeout": ("gate", "input_timeout"),
        "missing_ticks_passive": ("selector", "missing_ticks_passive"),
        "command_stale_time": ("selector", "stale_time"), "plausible_flow_factor": ("selector", "plausible_factor")}


@dataclass(frozen=True)
class Outputs:
    """The outputs of the gate's current tick are ready (`PlantRun.plant.outputs[0]`): publish
    them. refusals: the scheduled swaps refused at this tick."""

    refusals: tuple


@dataclass(frozen=True)
class Applied:
    """The current tick's commands are applied (the car steps with them next): say their swap,
    refusals and fault changes."""

    commands: TickCommands


@dataclass(frozen=True)
class Finished:
    """Tick n is stepped and nothing more is waited for."""


FINISHED = Finished()


def plant_at_rest(config, start_config, controller, road, dt, substeps):
    """The `Plant` of the car of `config` at tick 0: in the closed-loop equilibrium of `controller`
    on road sample `road` [m] (4,) under `start_config` (the run's configuration, where the active
    car starts), `substeps` RK4 substeps a tick of dt [s]."""
    x0, f0, _ = closed_loop_equilibrium(start_config, controller, road)
    return Plant(P.pack(config.shared), x0, f0, np.asarray(road, dtype=float)[None], dt, substeps)


class PlantRun:
    """The run of the car of `config` from the closed-loop equilibrium of `controller` on road
    sample 0, `substeps` RK4 substeps a tick, gated by `gate` (a `Lockstep`)."""

    def __init__(self, config, controller, substeps, gate):
        self.config, self.controller, self.substeps, self.gate = config, controller, substeps, gate
        self.plant = None  # until road sample 0
        self._said = None  # (tick, multiple of WAIT_SAY_S) of the last wait said

    def ticks(self, now):
        """What happens from here, in order, until the gate waits: Outputs (tick 0's once road
        sample 0 is there, then each stepped tick's), Applied before each step, Finished at the end.
        now(): the steady time [s] (it moves on while the car steps). The car's PlantFault
        propagates."""
        gate = self.gate
        while True:
            t = now()
            verdict = gate.ready(t)
            if isinstance(verdict, Waiting):
                return
            if isinstance(verdict, Done):
                gate.end(t)
                yield FINISHED
                return
            if self.plant is None:
                self.plant = plant_at_rest(self.config, self.config, self.controller, gate.road[0], gate.dt,
                                           self.substeps)
                yield Outputs(gate.start(now()))  # tick 0 waits from now, not from before the solve
            else:
                commands, road = gate.take(t)
                yield Applied(commands)
                self.plant.step(np.array([commands.u]), road[None])
                yield Outputs(gate.stepped(now()))

    def look(self, now, nodes_of):
        """The steady timer's look at the current tick at `now`: (the input silent past
        input_timeout, in words, or None; what the tick has waited for, in words, once every
        WAIT_SAY_S of its wait, or None). nodes_of(corners): the nodes of (set, corner) pairs."""
        gate = self.gate
        gate.expire(now)
        verdict = gate.ready(now)
        silent = gate.silent(now, verdict)
        waited = now - gate.wait_since
        if not isinstance(verdict, Waiting) or waited < WAIT_SAY_S or not gate.started:
            return silent, None
        said = (gate.k, int(waited // WAIT_SAY_S))
        if said == self._said:
            return silent, None
        self._said = said
        what = [f"commands of {', '.join(nodes_of(verdict.corners))}" if on == "commands" else gate.describe(on)
                for on in verdict.on]
        return silent, f"t = {gate.k * gate.dt:.4f} s has waited {waited:.0f} s for {'; '.join(what)}"

    def status(self, now):
        """The run's values for the node's status: tick, mode, the car's limit counters, the
        selector's status, the gate's timing."""
        gate, selector = self.gate, self.gate.selector
        values = {"tick": gate.k, "ticks": gate.n, "sim_time": gate.k * gate.dt,
                  "mode": "realtime" if gate.realtime else "lockstep"}
        if self.plant is not None:
            c = self.plant.counters[0]
            values.update(liftoff_time_s=c[0].tolist(), bump_stop_time_s=c[1].tolist(),
                          valve_saturated_ticks=[int(v) for v in c[2]], cavitation_time_s=c[3].tolist(),
                          static_force=self.plant.static_force[0].tolist())
        values.update(selector.status(), **gate.timing(now))
        return values


def run_parameters(controllers):
    """The plant node's own parameters (`Param`s): the run's gate, selector and initial state;
    controllers: the names a `controller` may take."""
    return (
        Param("controller", STR, "sliding", "", "controller whose closed-loop equilibrium is the initial state",
              choices=controllers),
        Param("realtime", BOOL, False, "", "pace to wall time instead of lockstep"),
        Param("command_timeout", FLOAT, 0.5, "s", "real time: wall time the end of the run waits for the "
              "last commands (lockstep waits for a live node however long it takes)", min=1e-3, max=60.0,
              read_only=False),
        Param("missing_ticks_passive", INT, 5, "", "ticks a lost node's corner holds its last command before "
              "its valve is closed (u = 0)", min=1, max=1000000, read_only=False),
        Param("recorder_lag", INT, 20, "", "lockstep: ticks the recorder may lag behind (0: do not wait)",
              min=0, max=400),
        Param("startup_timeout", FLOAT, 30.0, "s", "real time: wall time tick 0 waits for the first command "
              "of every corner (nodes start, discover and load their code)", min=1e-3, max=600.0),
        Param("input_timeout", FLOAT, 0.0, "s", "wall time without road sample or recorder progress after "
              "which the run fails (0: never; the launcher's evidence ends a run whose node died)", min=0.0,
              max=3600.0, read_only=False),
        Param("controller_set", STR, "", "", "the controller set whose commands are applied ('': the set "
              "under test, named by `controller`); set at run time: a swap at the next tick boundary",
              read_only=False),
        Param("swap_at", STR, "", "", "scheduled swaps, ';'-separated T:SET (sim time [s], set name)"),
        Param("standby_lag", INT, 20, "", "lockstep: ticks a standby set may lag behind", min=1, max=400),
        Param("standby_from_start", BOOL, True, "", "lockstep: tick 0 waits for the graph's standby sets, which "
              "are waited for from then on (false: each only once it has sent a command for every corner, as "
              "a set that joins the running graph)"),
        Param("command_stale_time", FLOAT, 0.05, "s", "real time: age of the latest command after which a "
              "corner is passive (steady clock)", min=1e-4, max=60.0, read_only=False),
        Param("plausible_flow_factor", FLOAT, 10.0, "", "a command beyond this times u_max (or NaN, infinite) "
              "closes the valve", min=1.0, max=1e6, read_only=False),
        Param("faults", STR, "", "", "injected faults of received valve commands, ';'-separated specs "
              "(suspension_ros.fault_injection)"),
    )


class PassiveReference:
    """The passive reference the recorder steps tick by tick (plain Python): the car of `config`
    with its valves closed (u = 0), from the closed-loop equilibrium of `controller` on road sample
    0 under the run's configuration `start_config` (where the active car starts; `simulate.run_passive`
    starts the batch twin from the active run's start too), `substeps` RK4 substeps a tick, ticks
    0..n. Its PlantFault is the reference's end, not the run's: `fault` {"message", "t"} and no more
    outputs."""

    def __init__(self, config, start_config, controller, substeps, n):
        self.config, self.start_config, self.controller, self.substeps, self.n = \
            config, start_config, controller, substeps, n
        self.plant = None  # until road sample 0
        self.k = -1  # the last tick whose outputs were given
        self.fault = None
        self._closed = np.zeros((1, 4))

    def road_sample(self, k, heights, dt):
        """The outputs (N_OUT,) of tick k from road sample k [m] (4,): tick 0's at the initial
        state, tick k's after the step from k-1 with closed valves; None for a sample past n or not
        the next (the reliable road comes in order, once), or once the reference faulted (the
        first time, `fault` says so)."""
        if self.fault is not None or k != self.k + 1 or k > self.n:
            return None
        road = np.asarray(heights, dtype=float)[None]
        if self.plant is None:
            self.plant = plant_at_rest(self.config, self.start_config, self.controller, road[0], dt, self.substeps)
        else:
            try:
                self.plant.step(self._closed, road)
            except PlantFault as exc:
                self.fault = {"message": str(exc).partition(": ")[2], "t": exc.time}  # not "scenario 0: "
                return None
        self.k = k
        return self.plant.outputs[0]
