"""The plant object: state, one control tick at a time, a batch of scenarios at once.

Integration: classic fourth-order Runge-Kutta with a fixed number of substeps per control
period (`plant.substeps`), valve flow held over the period (zero-order hold, as a digital
controller drives it) and road heights linear between ticks. The choice and the substep counts
rest on bench/integrator_choice.py (error against Radau at rtol 1e-9, and cost).

Two things a cavitating run brings are handled inside a substep (`advance`): an oil column that
opens or closes puts a kink in the right-hand side, stepped to rather than across; and the column
closing on a cavity drives the strut force so fast that the Bouc-Wen rate equation turns stiff
(|d(dh/dt)/dh| up to (gamma + alpha) |dF^_s/dt|, 4e4 1/s on the paper preset's pothole, where RK4
at its default substep of 0.33 ms is unstable: h ran to 1e4 N and more against its bound of
500 N), so steps are shortened while it is. Neither costs anything where it does not occur: a
run whose columns never separate and whose force never moves that fast is what it was, bit for
bit.
"""

import numpy as np

from . import model as m
from . import parameters as P
from .actuator import hysteresis_stiffness, valve_flow
from .corners import N_CORNERS
from .jit import njit

OK = -1
_ACC_P_NOT_POSITIVE = 2000

#: longest step h |d(dh/dt)/dh| of the hysteresis (RK4 is stable below 2.78). At 0.7 the paper
#: preset's bump event, which cavitates at every corner, is within 6e-4 of Radau (test_plant);
#: at 0.5 steps are already shortened in runs that never cavitate (the narrowest loop of the
#: hysteresis sweep at P = 1), which then change by a few per cent through the closed loop.
HYSTERESIS_STEP = 0.7
#: a step is never shortened below 1 / MAX_PIECES of a substep
MAX_PIECES = 1000
#: column switches stepped to per substep (beyond, a step goes across)
MAX_SPLITS = 8
#: regula falsi iterations locating a column switch, and the width of the bracket, as a fraction
#: of a substep, at which it stops
SWITCH_ITERATIONS = 20
SWITCH_TOLERANCE = 1e-6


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
        if x[m.ACC_P + i] <= 0.0:
            return _ACC_P_NOT_POSITIVE + i
    return OK


WORK_SIZE = 6 * m.N_STATE + m.N_OUT + 4 * m.N_WORK + 20


@njit(cache=True)
def _rk4_step(xb, k1, u, start, rate, p, fs, h, k2, k3, k4, xs, road, scratch, w):
    """xs = one classic RK4 step of length h from state xb, whose derivative k1 is given; road
    heights start (4,) at the step's start, moving at rate (4,); road is scratch (4,)."""
    for k in range(m.N_STATE):
        xs[k] = xb[k] + 0.5 * h * k1[k]
    for i in range(4):
        road[i] = start[i] + rate[i] * 0.5 * h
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


@njit(cache=True)
def _step_to_switch(xb, k1, u, start, rate, p, fs, step, corner, h, k2, k3, k4, xs, road, scratch, w):
    """Length of the RK4 step from xb that ends just past the opening or closing of the oil
    column of `corner`, found within `step` (xs holds that step's end state on entry and that of
    the returned one on exit): regula falsi, Illinois variant, on the column's excess pressure,
    whose sign differs at the two ends. The other arguments as for `_rk4_step`."""
    t_lo, e_lo = 0.0, m.column_excess(xb, p, corner)
    t_hi, e_hi = step, m.column_excess(xs, p, corner)
    side = 0
    at_hi = True
    for _ in range(SWITCH_ITERATIONS):
        t = t_lo + e_lo / (e_lo - e_hi) * (t_hi - t_lo)
        _rk4_step(xb, k1, u, start, rate, p, fs, t, k2, k3, k4, xs, road, scratch, w)
        e = m.column_excess(xs, p, corner)
        at_hi = (e >= 0.0) != (e_lo >= 0.0)
        if at_hi:
            t_hi, e_hi = t, e
            if side == 1:
                e_lo *= 0.5
            side = 1
        else:
            t_lo, e_lo = t, e
            if side == -1:
                e_hi *= 0.5
            side = -1
        if t_hi - t_lo <= SWITCH_TOLERANCE * h:
            break
    if not at_hi:
        _rk4_step(xb, k1, u, start, rate, p, fs, t_hi, k2, k3, k4, xs, road, scratch, w)
    return t_hi


@njit(cache=True)
def _stiffness(w, p):
    """Bound on |d(dh/dt)/dh| [1/s] of the four hysteresis states, from the force rates that the
    last evaluation of `model.derivatives` left in w."""
    stiff = 0.0
    for i in range(4):
        stiff = max(stiff, hysteresis_stiffness(w[m.W_FORCE_RATE, i], p[P.GAMMA], p[P.ALPHA], p[P.EXPONENT]))
    return stiff


@njit(cache=True)
def advance(x, static_force, command, road0, road1, p, period, substeps, y, counters, status, work):
    """Advance every scenario of the batch by one control period, in place.

    x (B, N_STATE) state; static_force (B, 4); command (B, 4) commanded valve flow [m^3/s];
    road0, road1 (B, 4) road heights at the start and the end of the period [m]; y (B, N_OUT)
    receives the outputs at the end; returns True if any scenario has failed; counters (B, 4, 4)
    accumulate lift-off time [s], bump-stop contact time [s], saturated ticks and cavitation time
    [s] per corner; status (B,) is OK or the first bad variable (state index, or 2000 + corner
    for p_a <= 0).
    Scenarios whose status is not OK are left untouched. work (WORK_SIZE,) is scratch space,
    passed in so that a tick allocates nothing.

    Each substep is one RK4 step unless the right-hand side forbids it: a step that an oil
    column's opening or closing (a kink of the right-hand side, `model.column_switch`) falls in
    is cut at it, and steps are shortened while the hysteresis rate is stiff (`HYSTERESIS_STEP`,
    judged at both ends of a step). The counters look at the state at the start of each substep.
    """
    n = x.shape[0]
    h = period / substeps
    shortest = h / MAX_PIECES
    ns = m.N_STATE
    k1 = work[0:ns]
    k2 = work[ns:2 * ns]
    k3 = work[2 * ns:3 * ns]
    k4 = work[3 * ns:4 * ns]
    xs = work[4 * ns:5 * ns]
    k_end = work[5 * ns:6 * ns]
    at = 6 * ns
    scratch = work[at:at + m.N_OUT]
    at += m.N_OUT
    w = work[at:at + 4 * m.N_WORK].reshape((m.N_WORK, 4))
    at += 4 * m.N_WORK
    u = work[at:at + 4]
    road = work[at + 4:at + 8]
    rate = work[at + 8:at + 12]
    start = work[at + 12:at + 16]
    end = work[at + 16:at + 20]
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
        m.derivatives(xb, u, road0[b], rate, p, fs, k1, scratch, w)
        stiff = _stiffness(w, p)
        code = OK
        for s in range(substeps):
            t0 = s * h
            for i in range(4):
                start[i] = road0[b, i] + rate[i] * t0
                if start[i] - xb[m.WHEEL_Z + i] <= 0.0:
                    counters[b, 0, i] += h
                if abs(scratch[m.Y_STROKE + i]) > smax:
                    counters[b, 1, i] += h
                if xb[m.CAVITY + i] > 0.0:
                    counters[b, 3, i] += h
            done = 0.0
            splits = 0
            last = False
            while not last:
                step = h - done
                last = True
                if stiff * step > HYSTERESIS_STEP:
                    piece = max(HYSTERESIS_STEP / stiff, shortest)
                    if piece < step:
                        step = piece
                        last = False
                while True:  # until a step is accepted
                    _rk4_step(xb, k1, u, start, rate, p, fs, step, k2, k3, k4, xs, road, scratch, w)
                    code = _check(xs)
                    if code != OK:
                        break
                    theta, corner = m.column_switch(xb, xs, p) if splits < MAX_SPLITS else (1.0, -1)
                    if theta < 1.0:
                        # a step across that kink would only be second-order accurate
                        last = False
                        splits += 1
                        step = _step_to_switch(xb, k1, u, start, rate, p, fs, step, corner, h, k2, k3, k4, xs, road,
                                               scratch, w)
                        code = _check(xs)
                        if code != OK:
                            break
                    m.settle_cavities(xs, p)
                    # the derivative at the step's end is the next step's first, or the tick's outputs
                    if last and s == substeps - 1:
                        m.derivatives(xs, u, road1[b], rate, p, fs, k_end, y[b], w)
                    else:
                        t_end = (s + 1) * h if last else t0 + done + step
                        for i in range(4):
                            end[i] = road0[b, i] + rate[i] * t_end
                        m.derivatives(xs, u, end, rate, p, fs, k_end, scratch, w)
                    stiff_end = _stiffness(w, p)
                    if stiff_end * step <= HYSTERESIS_STEP or step <= shortest:
                        break
                    step = max(min(HYSTERESIS_STEP / stiff_end, 0.8 * step), shortest)
                    last = False
                if code != OK:
                    break
                xb[:] = xs
                k1[:] = k_end
                stiff = stiff_end
                done += step
                for i in range(4):
                    start[i] = road0[b, i] + rate[i] * (t0 + done)
            if code != OK:
                status[b] = code
                failed = True
                break
    return failed


def buffer_size(batch):
    """Length of the one float buffer a `Plant` of `batch` scenarios keeps its arrays in (`views`).
    One buffer so that a tick's call of the compiled code passes four arguments, not twelve:
    numba's dispatcher works out the type of every argument on every call."""
    return 1 + P.SIZE + batch * (m.N_STATE + 8 + m.N_OUT + 16) + WORK_SIZE


@njit(cache=True)
def views(buffer, batch):
    """The arrays of a plant's buffer (`buffer_size`): period (1,), params (SIZE,), state
    (B, N_STATE), static_force (B, 4), road (B, 4), outputs (B, N_OUT), counters (B, 4, 4), work."""
    ns = m.N_STATE
    at = 1 + P.SIZE
    x = buffer[at:at + batch * ns].reshape((batch, ns))
    at += batch * ns
    static_force = buffer[at:at + 4 * batch].reshape((batch, 4))
    at += 4 * batch
    road = buffer[at:at + 4 * batch].reshape((batch, 4))
    at += 4 * batch
    y = buffer[at:at + batch * m.N_OUT].reshape((batch, m.N_OUT))
    at += batch * m.N_OUT
    counters = buffer[at:at + 16 * batch].reshape((batch, 4, 4))
    at += 16 * batch
    return buffer[0:1], buffer[1:1 + P.SIZE], x, static_force, road, y, counters, buffer[at:at + WORK_SIZE]


@njit(cache=True)
def _tick(buffer, ints, command, road_next):
    """`advance` on the arrays of a plant's buffer (`views`), ints being (substeps, status (B,));
    then the period's end on the road is the next one's start."""
    period, p, x, static_force, road, y, counters, work = views(buffer, ints.shape[0] - 1)
    failed = advance(x, static_force, command, road, road_next, p, period[0], ints[0], y, counters, ints[1:], work)
    if not failed:
        road[:] = road_next
    return failed


class PlantFault(RuntimeError):
    """The plant reached a physically impossible state; the message names corner, variable, time,
    and `time` [s] is that time as a number (the state at it is the impossible one)."""

    def __init__(self, message, time=None):  # None: unpickled (args hold the message only)
        super().__init__(message)
        self.time = time


def describe_fault(code, time):
    """Human-readable message for a status code from `advance` at sim time `time` [s]."""
    if code >= _ACC_P_NOT_POSITIVE:
        return f"corner {code - _ACC_P_NOT_POSITIVE + 1}: accumulator pressure p_a <= 0 at t = {time:.4f} s"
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
        state = np.atleast_2d(state)
        batch = state.shape[0]
        self._buffer = np.zeros(buffer_size(batch))
        (period_, self.params, self.state, self.static_force, self.road, self.outputs, self.counters,
         _) = views(self._buffer, batch)
        period_[0] = period
        self.params[:] = params
        self.state[:] = state
        self.static_force[:] = np.broadcast_to(static_force, (batch, N_CORNERS))
        self.road[:] = np.broadcast_to(road, (batch, N_CORNERS))
        self.ticks = 0
        self._ints = np.empty(batch + 1, dtype=np.int64)
        self._ints[0] = substeps
        self.status = self._ints[1:]
        self.status[:] = [_check(x) for x in self.state]
        if self.status.max() != OK:
            bad = int(np.flatnonzero(self.status != OK)[0])
            raise PlantFault(f"scenario {bad}: initial " + describe_fault(int(self.status[bad]), 0.0), 0.0)
        zero = np.zeros(N_CORNERS)
        for b in range(batch):
            self.outputs[b] = m.outputs(self.state[b], zero, self.road[b], zero, self.params, self.static_force[b])

    @property
    def period(self):
        """Control period [s], as the compiled tick reads it from the buffer."""
        return float(self._buffer[0])

    @property
    def substeps(self):
        """RK4 substeps per period, as the compiled tick reads them."""
        return int(self._ints[0])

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
        if _tick(self._buffer, self._ints, command, road_next):
            bad = int(np.flatnonzero(self.status != OK)[0])
            time = self.time + self.period
            raise PlantFault(f"scenario {bad}: " + describe_fault(int(self.status[bad]), time), time)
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

    @property
    def cavitation_time(self):
        """Time each cylinder spent with its oil column separated, V_cav > 0 [s] (B, 4)."""
        return self.counters[:, 3]
