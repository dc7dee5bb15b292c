"""The batch simulator: closed-loop runs of the plant with a registered controller, many
scenarios at once, and their passive twins on the same roads.

The order of one control tick is the contract the ROS graph reproduces in lockstep: at tick k the
controllers read the plant's outputs at t_k (body law first, then the strut laws with its
requested forces), and the plant holds their valve commands over [t_k, t_k+1] while the road
moves to its sample k+1.
"""

from dataclasses import dataclass

import numpy as np

from metrics.comfort import Trace, compute_metrics
from suspension_controller.closed_loop import ControllerSet, equilibria
from suspension_plant import model as m
from suspension_plant import parameters as P
from suspension_plant.jit import njit
from suspension_plant.plant import Plant, PlantFault

#: output columns a run keeps per tick: (name, first column, width)
RECORDED = (
    ("heave", m.Y_HEAVE, 1), ("roll", m.Y_ROLL, 1), ("pitch", m.Y_PITCH, 1),
    ("heave_acc", m.Y_HEAVE_ACC, 1), ("roll_acc", m.Y_ROLL_ACC, 1), ("pitch_acc", m.Y_PITCH_ACC, 1),
    ("stroke", m.Y_STROKE, 4), ("tyre_force", m.Y_TYRE_FORCE, 4), ("cylinder_pressure", m.Y_CYL_P, 4),
    ("valve_flow", m.Y_VALVE_FLOW, 4), ("strut_force", m.Y_STRUT_FORCE, 4),
    ("ideal_force", m.Y_IDEAL_FORCE, 4), ("road", m.Y_ROAD, 4),
)
#: the output columns RECORDED keeps, in its order
_COLUMNS = np.concatenate([np.arange(col, col + width) for _, col, width in RECORDED])


@njit(cache=True)
def _record(y, columns, recorded, k):
    """recorded[:, k] = y[:, columns] in one compiled call a tick, rather than a numpy assignment,
    with its fixed cost, for each of the 13 traces."""
    for b in range(y.shape[0]):
        for j in range(columns.shape[0]):
            recorded[b, k, j] = y[b, columns[j]]


def _traces(recorded):
    """{name: (B, n) or (B, n, width)}: views of the RECORDED columns of recorded (B, n, columns)."""
    traces, at = {}, 0
    for name, _, width in RECORDED:
        traces[name] = recorded[:, :, at] if width == 1 else recorded[:, :, at:at + width]
        at += width
    return traces


@dataclass
class RunResult:
    """Traces of a batch run: `traces[name]` is (B, n) or (B, n, 4), sampled at t_k = k dt,
    k = 1..n; `counters` (B, 4, 4) lift-off time [s], bump-stop time [s], saturated ticks,
    cavitation time [s]."""

    controller: str
    dt: float
    traces: dict
    counters: np.ndarray
    initial_state: np.ndarray
    static_force: np.ndarray

    @property
    def start(self):
        """(initial states (B, N_STATE), static forces (B, 4)): the passive twin starts here too."""
        return self.initial_state, self.static_force

    def trace(self, b=0):
        """The metrics' `Trace` of scenario b."""
        t = self.traces
        return Trace(self.dt, t["heave_acc"][b], t["roll_acc"][b], t["pitch_acc"][b], t["stroke"][b],
                     t["tyre_force"][b], t["cylinder_pressure"][b], t["valve_flow"][b],
                     self.counters[b, 0], self.counters[b, 1], self.counters[b, 2].astype(np.int64),
                     self.counters[b, 3])


def run(config, controller, roads, start=None, progress=None):
    """Closed-loop run of `controller` on roads (B, n+1, 4) [m]; returns a RunResult.

    `start` (states (B, N_STATE), static forces (B, 4)) defaults to each scenario's closed-loop
    equilibrium on its road's first sample. On an impossible state the plant's PlantFault
    (naming scenario, corner, variable and time) is raised with the run so far attached as
    `partial` (a RunResult of the ticks before the fault), so nothing is lost.
    `progress(k)`, if given, is called every 100 ticks.
    """
    roads = np.asarray(roads, dtype=float)
    batch, n = roads.shape[0], roads.shape[1] - 1
    p = P.pack(config.shared)
    dt = 1.0 / config.shared["control_rate_hz"]
    if start is None:
        start = equilibria(config, controller, roads[:, 0])
    x0, f0 = start
    plant = Plant(p, x0, f0, roads[:, 0], dt, config.nodes["plant"]["substeps"])
    laws = ControllerSet.build(config, controller)
    recorded = np.empty((batch, n, _COLUMNS.size))
    y = plant.outputs  # every law resets itself from its first measurements
    for k in range(n):
        try:
            y = plant.step(laws.step(y), roads[:, k + 1])
        except PlantFault as fault:
            fault.partial = RunResult(controller, dt, _traces(recorded[:, :k]), plant.counters.copy(), x0, f0)
            raise
        _record(y, _COLUMNS, recorded, k)
        if progress is not None and k % 100 == 0:
            progress(k)
    return RunResult(controller, dt, _traces(recorded), plant.counters.copy(), x0, f0)


def run_passive(config, roads, start):
    """The passive twin of a run on roads (B, n+1, 4) from its `start`: (RunResult,
    reference_fault). A twin that reaches an impossible state is a reference that ends there, not
    the end of the run: its RunResult then holds the ticks before the fault, and reference_fault
    is {"message", "t"} (t [s] the fault time), else None. One scenario only: a batch of several
    raises the PlantFault (run each alone, as the sweep does, so the others are not cut short)."""
    try:
        return run(config, "passive", roads, start=start), None
    except PlantFault as fault:
        if np.shape(roads)[0] != 1 or getattr(fault, "partial", None) is None:
            raise
        # "scenario 0: " says nothing of a batch of one
        return fault.partial, {"message": str(fault).partition(": ")[2], "t": fault.time}


def evaluate(config, active, passive, b=0, reference_fault=None):
    """{"Jc", "Ja", "Wk", "window_s", "reference_fault", "metrics"} of scenario b of an active run
    against its passive twin (from `run_passive`: cut short at its `reference_fault`)."""
    p = P.pack(config.shared)
    static_tyre = active.static_force[b] + p[P.WHEEL_MASS] * p[P.GRAVITY]
    reference = passive.trace(b) if passive.traces["heave_acc"].shape[1] else None
    return compute_metrics(active.trace(b), reference, p[P.STROKE_MAX], static_tyre,
                           config.nodes["metrics"]["warmup"], reference_fault)

