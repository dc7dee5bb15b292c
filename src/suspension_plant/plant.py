"""The plant object: state, one control tick at a time, a batch of scenarios at once.

Integration: classic fourth-order Runge-Kutta with a fixed number of substeps per control
period (`plant.substeps`), valve flow held over the period (zero-order hold, as a digital
controller drives it) and road heights linear between ticks. The choice and the substep counts
rest on bench/integrator_choice.py (error against Radau at rtol 1e-9, and cost).
"""

import numpy as np
from numba import njit

from . import model as m
from . import parameters as P
from .actuator import valve_flow
from .corners import N_CORNERS

OK = -1
_CYL_P_NOT_POSITIVE = 1000
_ACC_P_NOT_POSITIVE = 2000


@njit(cache=True)
def _check(x):
    # corner states first: a blow-up reaches the body sums within one evaluation, so a corner
    # variable that is not finite is closer to the cause than the body's
    for k in range(m.WHEEL_Z, m.N_STATE):
        if not np.isfinite(x[k]):
            return k
    for k in range(m.WHEEL_Z):
        if not np.isfinite(x[k]):
            return k
    for i in range(4):
        if x[m.CYL_P + i] <= 0.0:
            return _CYL_P_NOT_POSITIVE + i
        if x[m.ACC_P + i] <= 0.0:
            return _ACC_P_NOT_POSITIVE + i
    return OK


WORK_SIZE = 5 * m.N_STATE + m.N_OUT + 4 * m.N_WORK + 12


@njit(cache=True)
def advance(x, static_force, command, road0, road1, p, period, substeps, y, counters, status, work):
    """Advance every scenario of the batch by one control period, in place.

    x (B, N_STATE) state; static_force (B, 4); command (B, 4) commanded valve flow [m^3/s];
    road0, road1 (B, 4) road heights at the start and the end of the period [m]; y (B, N_OUT)
    receives the outputs at the end; returns True if any scenario has failed; counters (B, 3, 4) accumulate lift-off time [s], bump-stop
    contact time [s] and saturated ticks per corner; status (B,) is OK or the first bad
    variable (state index, or 1000 + corner for p_c <= 0, 2000 + corner for p_a <= 0).
    Scenarios whose status is not OK are left untouched. work (WORK_SIZE,) is scratch space,
    passed in so that a tick allocates nothing.
    """
    n = x.shape[0]
    h = period / substeps
    ns = m.N_STATE
    k1 = work[0:ns]
    k2 = work[ns:2 * ns]
    k3 = work[2 * ns:3 * ns]
    k4 = work[3 * ns:4 * ns]
    xs = work[4 * ns:5 * ns]
    at = 5 * ns
    scratch = work[at:at + m.N_OUT]
    at += m.N_OUT
    w = work[at:at + 4 * m.N_WORK].reshape((m.N_WORK, 4))
    at += 4 * m.N_WORK
    u = work[at:at + 4]
    road = work[at + 4:at + 8]
    rate = work[at + 8:at + 12]
    smax = p[P.STROKE_MAX]
    failed = False
    for b in range(n):
        if status[b] != OK:
            failed = True
            continue
        for i in range(4):
            u[i], sat = valve_flow(command[b, i], p[P.MAX_FLOW], p[P.DZ_LEFT], p[P.DZ_RIGHT], p[P.DZ_SLOPE])
            if sat:
                counters[b, 2, i] += 1.0
            rate[i] = (road1[b, i] - road0[b, i]) / period
        xb = x[b]
        fs = static_force[b]
        for s in range(substeps):
            t0 = s * h
            for i in range(4):
                road[i] = road0[b, i] + rate[i] * t0
            m.derivatives(xb, u, road, rate, p, fs, k1, scratch, w)
            for i in range(4):
                if road[i] - xb[m.WHEEL_Z + i] <= 0.0:
                    counters[b, 0, i] += h
                if abs(scratch[m.Y_STROKE + i]) > smax:
                    counters[b, 1, i] += h
            for k in range(m.N_STATE):
                xs[k] = xb[k] + 0.5 * h * k1[k]
            for i in range(4):
                road[i] += rate[i] * 0.5 * h
            m.derivatives(xs, u, road, rate, p, fs, k2, scratch, w)
            for k in range(m.N_STATE):
                xs[k] = xb[k] + 0.5 * h * k2[k]
            m.derivatives(xs, u, road, rate, p, fs, k3, scratch, w)
            for k in range(m.N_STATE):
                xs[k] = xb[k] + h * k3[k]
            for i in range(4):
                road[i] += rate[i] * 0.5 * h
            m.derivatives(xs, u, road, rate, p, fs, k4, scratch, w)
            for k in range(m.N_STATE):
                xs[k] = xb[k] + h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
            code = _check(xs)
            if code != OK:
                status[b] = code
                break
            xb[:] = xs
        if status[b] == OK:
            m.derivatives(xb, u, road1[b], rate, p, fs, k1, y[b], w)
        else:
            failed = True
    return failed


class PlantFault(RuntimeError):
    """The plant reached a physically impossible state; the message names corner, variable, time."""


def describe_fault(code, time):
    """Human-readable message for a status code from `advance` at sim time `time` [s]."""
    if code >= _ACC_P_NOT_POSITIVE:
        return f"corner {code - _ACC_P_NOT_POSITIVE + 1}: accumulator pressure p_a <= 0 at t = {time:.4f} s"
    if code >= _CYL_P_NOT_POSITIVE:
        return (f"corner {code - _CYL_P_NOT_POSITIVE + 1}: cylinder pressure p_c <= 0 (cavitation) "
                f"at t = {time:.4f} s")
    name = m.STATE_NAMES[code]
    where = f"corner {int(name[-2]) + 1}: " if name.endswith("]") else "body: "
    return f"{where}state {name.split('[')[0]} is not finite at t = {time:.4f} s"


class Plant:
    """A batch of B plants stepped one control period at a time.

    Parameters
    ----------
    params : (parameters.SIZE,) parameter vector (`parameters.pack`).
    state : (B, N_STATE) initial state, e.g. from `equilibrium.static_state`.
    static_force : (B, 4) ideal strut forces of that initial equilibrium [N].
    road : (B, 4) road heights at t = 0 [m].
    period : control period [s]; substeps : RK4 substeps per period.
    """

    def __init__(self, params, state, static_force, road, period, substeps):
        self.params = np.ascontiguousarray(params, dtype=float)
        self.state = np.array(np.atleast_2d(state), dtype=float)
        batch = self.state.shape[0]
        self.static_force = np.ascontiguousarray(np.broadcast_to(static_force, (batch, N_CORNERS)), dtype=float)
        self.period = float(period)
        self.substeps = int(substeps)
        self.ticks = 0
        self.road = np.array(np.broadcast_to(road, (batch, N_CORNERS)), dtype=float)
        self.outputs = np.empty((batch, m.N_OUT))
        self.counters = np.zeros((batch, 3, N_CORNERS))
        self.status = np.array([_check(x) for x in self.state], dtype=np.int64)
        if self.status.max() != OK:
            bad = int(np.flatnonzero(self.status != OK)[0])
            raise PlantFault(f"scenario {bad}: initial " + describe_fault(int(self.status[bad]), 0.0))
        self._work = np.empty(WORK_SIZE)
        zero = np.zeros(N_CORNERS)
        for b in range(batch):
            self.outputs[b] = m.outputs(self.state[b], zero, self.road[b], zero, self.params, self.static_force[b])

    @property
    def time(self):
        """Sim time of the current state [s]."""
        return self.ticks * self.period

    def step(self, command, road_next):
        """Advance one control period with valve commands (B, 4) [m^3/s] held over it, the road
        moving linearly to `road_next` (B, 4) [m]. Returns the outputs (B, N_OUT) at the new time.

        Raises PlantFault naming corner, variable and time if a scenario reaches an impossible
        state (the state of the other scenarios stays valid).
        """
        if advance(self.state, self.static_force, command, self.road, road_next, self.params,
                   self.period, self.substeps, self.outputs, self.counters, self.status, self._work):
            bad = int(np.flatnonzero(self.status != OK)[0])
            raise PlantFault(f"scenario {bad}: " + describe_fault(int(self.status[bad]), self.time + self.period))
        self.road[:] = road_next
        self.ticks += 1
        return self.outputs

    @property
    def liftoff_time(self):
        """Time each wheel spent off the road [s] (B, 4)."""
        return self.counters[:, 0]

    @property
    def bump_stop_time(self):
        """Time each strut spent beyond |s_c| = s_c,max, on its bump stop [s] (B, 4)."""
        return self.counters[:, 1]

    @property
    def saturated_ticks(self):
        """Control ticks with the valve command saturated at u_max (B, 4)."""
        return self.counters[:, 2]
