"""The batch simulator: closed-loop runs of the plant with a registered controller, many
scenarios at once, and their passive twins on the same roads.

The order of one control tick is the contract the ROS graph reproduces in lockstep: at tick k the
controllers read the plant's outputs at t_k (body law first, then the strut laws with its
requested forces), and the plant holds their valve commands over [t_k, t_k+1] while the road
moves to its sample k+1.
"""

import re
from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from metrics.comfort import Trace, compute_metrics
from suspension_controller import registry
from suspension_controller.settings import BODY_SECTION, STRUT_SECTION, controller_model, own_settings
from suspension_controller.signals import BodyMeasurement, StrutMeasurement
from suspension_plant import equilibrium, model as m, parameters as P
from suspension_plant.geometry import cylinder_kinematics, design_length, mount_height
from suspension_plant.plant import Plant, PlantFault

from .config import ConfigError

#: output columns a run keeps per tick: (name, first column, width)
RECORDED = (
    ("heave", m.Y_HEAVE, 1), ("roll", m.Y_ROLL, 1), ("pitch", m.Y_PITCH, 1),
    ("heave_acc", m.Y_HEAVE_ACC, 1), ("roll_acc", m.Y_ROLL_ACC, 1), ("pitch_acc", m.Y_PITCH_ACC, 1),
    ("stroke", m.Y_STROKE, 4), ("tyre_force", m.Y_TYRE_FORCE, 4), ("cylinder_pressure", m.Y_CYL_P, 4),
    ("valve_flow", m.Y_VALVE_FLOW, 4), ("strut_force", m.Y_STRUT_FORCE, 4),
    ("ideal_force", m.Y_IDEAL_FORCE, 4), ("road", m.Y_ROAD, 4),
)


@dataclass
class ControllerSet:
    """The laws of one controller for all four corners, built from a configuration."""

    name: str
    body: object
    strut: object

    @classmethod
    def build(cls, config, name):
        """Body and strut law of controller `name`, each with its own model of the vehicle
        (`model.*` overrides in its section) and settings from the config. A setting a law
        refuses (a cross-check the schema's ranges cannot make, e.g. T_L below the control period)
        raises ConfigError naming the section's keys the law's reason mentions."""
        spec = registry.get(name)
        period = 1.0 / config.shared["control_rate_hz"]
        laws = []
        for section, make in ((BODY_SECTION, spec.make_body_law), (STRUT_SECTION, spec.make_strut_law)):
            given = config.nodes.get(section, {})
            try:
                laws.append(make(controller_model(config.shared, given), own_settings(given), period))
            except (ValueError, KeyError) as exc:
                keys = [f"{section}.{s.key}" for s in spec.settings_table(section)
                        if re.search(rf"(?<![\w.]){re.escape(s.key)}(?![\w])", str(exc))]
                raise ConfigError(f"{', '.join(keys) or section}: refused by controller {name!r}: {exc}") from None
        return cls(name, *laws)

    def step(self, y):
        """Valve commands (B, 4) [m^3/s] for the plant outputs y (B, N_OUT) of this tick."""
        request = (None, None) if self.body is None else self.body.step(BodyMeasurement.from_outputs(y))
        return self.strut.step(StrutMeasurement.from_outputs(y), *request)


def check_controllers(config, names):
    """ConfigError (naming the key) if a law of a controller in `names` refuses the configuration's
    settings; unknown names are left to the caller. Commands call it before anything runs, since
    the equilibrium and the graph's nodes would otherwise meet the refusal as a traceback."""
    for name in dict.fromkeys(names):
        if name in registry.names():
            ControllerSet.build(config, name)


def closed_loop_equilibrium(config, controller, road=None):
    """Initial state (N_STATE,), its ideal strut forces (4,) and body pose (3,) at which the
    closed loop of `controller` rests with its wheels on road heights `road` (4,) [m] (default
    flat at 0; MODEL.md: the barrier leaves the body a few millimetres below its reference).
    A controller without a rest law (passive) rests at the references (0, 0, 0) with the static
    load split."""
    p = P.pack(config.shared)
    spec = registry.get(controller)
    body_section = config.nodes.get(BODY_SECTION, {})
    strut_section = config.nodes.get(STRUT_SECTION, {})
    model = controller_model(config.shared, strut_section)
    body_model = controller_model(config.shared, body_section)

    def rest(pose, strokes):
        return spec.rest_forces(pose, strokes, body_model, own_settings(body_section),
                                own_settings(strut_section), strut_model=model)

    road = np.zeros(4) if road is None else np.asarray(road, dtype=float)
    if rest(np.zeros(3), np.zeros(4)) is None:
        x, forces = equilibrium.static_state(p, road=road)
        return x, forces, np.zeros(3)

    def forces_at(pose):
        # per corner, the stroke depends on the wheel height, which depends on the force carried:
        # a few fixed-point passes converge since the barrier is soft against the tyre
        forces = equilibrium.static_loads(p)
        for _ in range(50):
            strokes = _strokes(p, pose, forces, road)
            new = np.asarray(rest(pose, strokes), dtype=float)
            if np.max(np.abs(new - forces)) < 1e-9 * np.max(np.abs(forces)):
                return new
            forces = new
        return forces

    def residual(pose):
        f = forces_at(pose)
        x = p[P.CORNER_X:P.CORNER_X + 4]
        y = p[P.CORNER_Y:P.CORNER_Y + 4]
        weight = p[P.BODY_MASS] * p[P.GRAVITY]
        return np.array([(f.sum() - weight) / weight, (y @ f) / weight, (x @ f) / weight])

    try:
        sol = root(residual, np.zeros(3), method="hybr", tol=1e-13)
        worst = np.max(np.abs(residual(sol.x)))
        if worst > 1e-10:  # relative to the weight: below a milligram-force
            raise ValueError(f"residual {worst:.1e} of the weight: {sol.message}")
        forces = forces_at(sol.x)
        x, forces = equilibrium.static_state(p, *sol.x, strut_forces=forces, road=road)
    except ValueError as exc:  # a wheel unloaded or a stroke beyond its limit on the way
        raise NoEquilibrium(f"controller {controller!r} has no closed-loop rest state within the strokes "
                            f"and tyre loads of this car (its own model may be far from the plant): {exc}") from None
    return x, forces, sol.x


class NoEquilibrium(RuntimeError):
    """The closed loop of a controller cannot rest on this car (e.g. its model's mass is far off)."""


def equilibria(config, controller, road0):
    """Closed-loop equilibria (B, N_STATE) and static forces (B, 4) for first road samples (B, 4)."""
    starts = [closed_loop_equilibrium(config, controller, r)[:2] for r in np.atleast_2d(road0)]
    return np.array([s[0] for s in starts]), np.array([s[1] for s in starts])


def _strokes(p, pose, forces, road):
    strokes = np.empty(4)
    for i in range(4):
        wheel = road[i] - equilibrium.tyre_deflection(p, forces[i] + p[P.WHEEL_MASS] * p[P.GRAVITY])
        dz = mount_height(pose[0], pose[1], pose[2], p[P.CORNER_X + i], p[P.CORNER_Y + i]) - wheel
        strokes[i] = cylinder_kinematics(dz, p[P.L1], p[P.L2])[0] - design_length(p[P.L1], p[P.L2])
    return strokes


@dataclass
class RunResult:
    """Traces of a batch run: `traces[name]` is (B, n) or (B, n, 4), sampled at t_k = k dt,
    k = 1..n; `counters` (B, 3, 4) lift-off time [s], bump-stop time [s], saturated ticks."""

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
                     self.counters[b, 0], self.counters[b, 1], self.counters[b, 2].astype(np.int64))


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
    traces = {name: np.empty((batch, n) if width == 1 else (batch, n, width)) for name, _, width in RECORDED}
    y = plant.outputs  # every law resets itself from its first measurements
    for k in range(n):
        try:
            y = plant.step(laws.step(y), roads[:, k + 1])
        except PlantFault as fault:
            fault.partial = RunResult(controller, dt, {name: v[:, :k] for name, v in traces.items()},
                                      plant.counters.copy(), x0, f0)
            raise
        for name, col, width in RECORDED:
            traces[name][:, k] = y[:, col] if width == 1 else y[:, col:col + width]
        if progress is not None and k % 100 == 0:
            progress(k)
    return RunResult(controller, dt, traces, plant.counters.copy(), x0, f0)


def evaluate(config, active, passive, b=0):
    """{"Jc", "Ja", "metrics"} of scenario b of an active run against its passive twin."""
    p = P.pack(config.shared)
    static_tyre = active.static_force[b] + p[P.WHEEL_MASS] * p[P.GRAVITY]
    return compute_metrics(active.trace(b), passive.trace(b), p[P.STROKE_MAX], static_tyre,
                           config.nodes["metrics"]["warmup"])
