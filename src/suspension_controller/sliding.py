"""Lower level: the sliding strut law (docs/model.md "Lower level", paper eq. 16 to 18).

Macro variable, one per strut, on the ideal force F^_s computed by the controller's own model
from the measured p_c, stroke and stroke rate (`actuator_model.IdealStrutModel`):

    psi = F^_s - F_r + a tan(pi s_c / (2 s_c,max))
    T_L psi' + psi = -T_L K sat(psi / Phi)          (K = 0 by default: the paper's eq. 18)

Solved for the valve flow u with the ideal actuator equations, the stroke acceleration s_c''
neglected (not measured):

    F^_s' (wanted) = F_r' - a (pi / (2 s_c,max)) sec^2(pi s_c / (2 s_c,max)) s_c' - psi / T_L
                     - K sat(psi / Phi)
    p_c' = (F^_s' - F_c (dG/ds_c) s_c') / (G A_c),   u = p_c' (V0 + A_c s_c) / beta - q_a + A_c s_c'

Digital implementation [reconstructed]: the command is held over the control period h (1 ms),
and two effects of the hold are compensated by default (each can be switched off to get the
law as printed, evaluated at the samples):
* ``stroke_rate_prediction: half_period``: the stroke rate in the law is extrapolated to the
  middle of the coming period, s_c'(k) + (s_c'(k) - s_c'(k-1)) / 2. The oil column is stiff
  (about 2e7 N/m at the wheel on the paper preset), so a held A_c s_c' that lags the wheel's
  motion by half a period acts like a spurious damper of about that stiffness times h/2; on a
  force step with the real plant at h = 1 ms it bent psi(t)/psi(0) away from exp(-t/T_L) by
  up to 0.45, against 0.05 with the prediction.
* ``held_command: exact``: the orifice and accumulator are linearised at the measured state
  and u is chosen so that the pressure change at the end of the held period is the wanted one
  (`actuator_model.held_flow`). On the paper preset the orifice is so small that
  this equals the continuous law; on the realistic preset the orifice's time constant is
  below a period, the pumped oil flows on into the accumulator, and the continuous law
  converged about three times slower than T_L.

Defaults [reconstructed]: a = 90 N (docs/model.md: it reproduces eq. 27's z_us = -0.01027 m);
T_L = 0.01 s, ten 1 ms control periods: 20 times faster than the upper level's double pole at
5 rad/s (lambda = 10, 25), so the two levels separate as the paper's decomposition assumes, and
slow enough that the hold changes the convergence by only about 5 % (a held command realises
psi_{k+1} = (1 - h/T_L) psi_k, forward Euler of exp(-h/T_L)).

The tangent barrier is continued by its tangent line beyond |s_c| = barrier_clip * s_c,max (a
stroke on the bump stop would otherwise fold tan() back to the wrong sign).
"""

import math
import warnings

import numpy as np

from suspension_params import POSITIVE
from suspension_plant.jit import njit

from .actuator_model import IdealStrutModel, as_shape, held_flow, strut_terms
from .settings import resolve, setting
from .signals import ALL_CORNERS

SLIDING_SETTINGS = (
    setting("barrier_gain", 90.0, "N", "stroke barrier gain a of psi = F^_s - F_r + a tan(pi s_c / (2 s_c,max)) "
            "[reconstructed: reproduces eq. 27]", min=0.0),
    setting("time_constant", 0.01, "s", "convergence time constant T_L of T_L psi' + psi = 0 (eq. 18) "
            "[reconstructed]; at least one control period", **POSITIVE, max=1.0),
    setting("barrier_clip", 0.98, "", "fraction of s_c,max beyond which the tangent barrier continues as a "
            "straight line", min=0.5, max=1.0, max_exclusive=True),
    setting("switching_gain", 0.0, "N/s", "boundary-layer switching gain K of T_L psi' + psi = "
            "-T_L K sat(psi / Phi); 0 = off (the paper's continuous eq. 18)", min=0.0),
    setting("boundary_layer", 100.0, "N", "boundary-layer width Phi of the switching term", **POSITIVE),
    setting("stroke_rate_prediction", "half_period", "", "stroke rate used for the held command: the "
            "measured one (none) or its extrapolation to the middle of the coming control period, "
            "s_c' + (s_c'(k) - s_c'(k-1)) / 2 (half_period) [reconstructed, digital implementation]",
            choices=("half_period", "none")),
    setting("held_command", "exact", "", "how u is derived: the pressure change over the held control period "
            "with the orifice and accumulator linearised at the measured state (exact), or the printed continuous "
            "law at the sample (continuous) [reconstructed, digital implementation]",
            choices=("exact", "continuous")),
)


#: indices of `SlidingStrutLaw.params`, the law's constants as one float vector for the kernels
# (PREDICT 1 with the half-period stroke-rate prediction; HOLD the held period [s], 0 for the
# continuous law)
(BARRIER_GAIN, BARRIER_K, BARRIER_LIMIT, TIME_CONSTANT, SWITCHING_GAIN, BOUNDARY_LAYER, PREDICT, HOLD,
 N_PARAMS) = range(9)


@njit(cache=True)
def barrier(stroke, gain, k, limit):
    """(b [N], db/ds_c [N/m]) of the tangent barrier a tan(k s_c), k = pi / (2 s_c,max), at one
    stroke [m], continued as its tangent line beyond |s_c| = limit."""
    inner = min(max(stroke, -limit), limit)
    t = math.tan(k * inner)
    slope = gain * k * (1.0 + t * t)
    return gain * t + slope * (stroke - inner), slope


@njit(cache=True)
def psi_rate(psi, time_constant, switching_gain, boundary_layer):
    """Wanted dpsi/dt [N/s] for the macro variable psi [N]: -psi/T_L - K sat(psi/Phi) (K = 0: off)."""
    rate = -psi / time_constant
    if switching_gain > 0.0:
        rate = rate - switching_gain * min(max(psi / boundary_layer, -1.0), 1.0)
    return rate


@njit(cache=True)
def measured_strut(model, precharge, law, stroke, stroke_rate, cylinder_pressure, accumulator_pressure,
                   previous_rate, b, c):
    """(model terms `strut_terms`, held stroke rate [m/s]) of strut (b, c) of the measurement
    arrays (B, C). The held rate is the measured one, or with the half-period prediction
    (law[PREDICT]) its extrapolation to the middle of the coming period from the stroke-rate
    memory previous_rate (B, C), whose element (b, c) is then set to the measured rate."""
    rate = stroke_rate[b, c]
    terms = strut_terms(model, precharge[c], stroke[b, c], rate, cylinder_pressure[b, c], accumulator_pressure[b, c])
    held = rate + 0.5 * (rate - previous_rate[b, c]) if law[PREDICT] != 0.0 else rate
    previous_rate[b, c] = rate
    return terms, held


@njit(cache=True)
def sliding_demand(law, force, stroke, stroke_rate, requested_force, requested_force_rate):
    """(psi [N], wanted rate of `force` [N/s]) of one strut: psi = force - F_r + b(s_c) and
    F_r' - db/ds_c s_c' + psi_rate(psi), so that T_L psi' + psi = -T_L K sat(psi/Phi). `force` is
    the law's force estimate (F^_s for the sliding law), `stroke_rate` the held one."""
    b, db = barrier(stroke, law[BARRIER_GAIN], law[BARRIER_K], law[BARRIER_LIMIT])
    psi = force - requested_force + b
    wanted = requested_force_rate - db * stroke_rate + psi_rate(psi, law[TIME_CONSTANT], law[SWITCHING_GAIN],
                                                                 law[BOUNDARY_LAYER])
    return psi, wanted


@njit(cache=True)
def _sliding_kernel(model, precharge, law, stroke, stroke_rate, cylinder_pressure, accumulator_pressure,
                    requested_force, requested_force_rate, previous_rate, psi, command):
    """One tick of the sliding law at every strut (b, c).

    model (actuator_model.N_PARAMS,), precharge (C,): the controller's strut model; law
    (N_PARAMS,): the law's constants; the measurement, F_r and F_r' (B, C). Writes the macro
    variable psi [N] and the valve flow command [m^3/s] (B, C) and sets previous_rate (B, C),
    the stroke-rate memory, to the measured stroke rate.
    """
    for b in range(stroke.shape[0]):
        for c in range(stroke.shape[1]):
            terms, rate = measured_strut(model, precharge, law, stroke, stroke_rate, cylinder_pressure,
                                         accumulator_pressure, previous_rate, b, c)
            psi[b, c], wanted = sliding_demand(law, terms[0], stroke[b, c], rate, requested_force[b, c],
                                               requested_force_rate[b, c])
            command[b, c] = held_flow(model, terms, wanted, rate, law[HOLD])


class StrutBarrier:
    """The tangent stroke barrier b(s_c) = a tan(pi s_c / (2 s_c,max)) and its slope db/ds_c."""

    def __init__(self, gain, stroke_max, clip):
        self.gain = float(gain)
        self.stroke_max = float(stroke_max)
        self.clip = float(clip)
        self.k = math.pi / (2.0 * self.stroke_max)
        self.limit = self.clip * self.stroke_max

    def __call__(self, stroke):
        """(b [N], db/ds_c [N/m]) with the stroke (any shape) [m] (`barrier` elementwise)."""
        return np.vectorize(barrier, otypes=(float, float))(stroke, self.gain, self.k, self.limit)


class SlidingStrutLaw:
    """The paper's sliding strut law for the C corners one node serves.

    Law(model, settings, period, corners); step(strut, requested_force, requested_force_rate)
    -> valve flow command (B, C) [m^3/s]. Its only state is the previous stroke rate, for the
    half-period prediction; reset sets it to the measured one. One tick is `_sliding_kernel`.
    """

    SETTINGS = SLIDING_SETTINGS

    def __init__(self, model, settings, period, corners=ALL_CORNERS):
        self.settings = resolve(type(self).SETTINGS, settings)
        self.period = float(period)
        self.corners = tuple(int(c) for c in corners)
        s = self.settings
        if s["time_constant"] < self.period:
            raise ValueError(f"time_constant T_L = {s['time_constant']} s is below the control period "
                             f"{self.period} s: the sampled loop psi_k+1 = (1 - h/T_L) psi_k would oscillate")
        self.time_constant = s["time_constant"]
        self.switching_gain = s["switching_gain"]
        self.boundary_layer = s["boundary_layer"]
        if self.switching_gain > 0.0:
            # inside the layer the held command realises psi_k+1 = (1 - h (1/T_L + K/Phi)) psi_k:
            # above 1 psi flips sign every tick, above 2 the flips grow, and the command dithers
            # through the valve dead zone at the layer's edge instead of converging
            per_tick = self.period * (1.0 / self.time_constant + self.switching_gain / self.boundary_layer)
            if per_tick > 2.0:
                raise ValueError(f"switching_gain K = {self.switching_gain} N/s with boundary_layer Phi = "
                                 f"{self.boundary_layer} N gives h (1/T_L + K/Phi) = {per_tick:.3g} > 2 at the "
                                 f"control period h = {self.period} s: the sampled loop inside the layer is "
                                 f"unstable{self._monotone_hint()}")
            if per_tick > 1.0:
                warnings.warn(f"boundary layer Phi = {self.boundary_layer} N is thin for K = {self.switching_gain} "
                              f"N/s at this period: inside it psi changes sign every tick (h (1/T_L + K/Phi) "
                              f"= {per_tick:.2f} > 1; above 2 it is refused)", stacklevel=2)
        self.predict = s["stroke_rate_prediction"] == "half_period"
        self.hold = self.period if s["held_command"] == "exact" else None
        self.actuator = IdealStrutModel(model, self.corners)
        self.barrier = StrutBarrier(s["barrier_gain"], model["strut.stroke_max"], s["barrier_clip"])
        self.params = np.empty(N_PARAMS)
        self.params[[BARRIER_GAIN, BARRIER_K, BARRIER_LIMIT]] = self.barrier.gain, self.barrier.k, self.barrier.limit
        self.params[[TIME_CONSTANT, SWITCHING_GAIN, BOUNDARY_LAYER]] = (self.time_constant, self.switching_gain,
                                                                         self.boundary_layer)
        self.params[PREDICT] = float(self.predict)
        self.params[HOLD] = 0.0 if self.hold is None else self.hold
        self.macro_variable = None
        self._previous_rate = None

    def _monotone_hint(self):
        """The boundary layer that makes the sampled loop monotone, h (1/T_L + K/Phi) <= 1, as a
        clause of the refusal ("" at T_L = h, where no layer does)."""
        room = 1.0 - self.period / self.time_constant
        if room <= 0.0:
            return ""
        return f"; boundary_layer >= {self.switching_gain * self.period / room:.3g} N makes it monotone"

    def _check(self, strut):
        if tuple(strut.corners) != self.corners:
            raise ValueError(f"measurement of corners {tuple(strut.corners)} given to the law of corners {self.corners}")

    def _measured(self, strut):
        """Checked measurement arrays (stroke, stroke rate, p_c, p_a), each (B, C), for the
        kernels; (re)starts the stroke-rate memory if it is missing or of another shape."""
        self._check(strut)
        stroke = np.asarray(strut.stroke, dtype=float)
        shape = stroke.shape
        rate = as_shape(strut.stroke_rate, shape)
        if self._previous_rate is None or self._previous_rate.shape != shape:
            self._previous_rate = np.array(rate)
        return stroke, rate, as_shape(strut.cylinder_pressure, shape), as_shape(strut.accumulator_pressure, shape)

    def force_rate_law(self, psi):
        """Wanted dpsi/dt [N/s] for the macro variable psi [N] (any shape): -psi/T_L - K sat(psi/Phi)."""
        return np.vectorize(psi_rate, otypes=(float,))(psi, self.time_constant, self.switching_gain,
                                                       self.boundary_layer)

    def reset(self, strut, requested_force=None, requested_force_rate=None):
        """Initialise the stroke-rate memory from the measurement (bumpless take-over)."""
        self._check(strut)
        self._previous_rate = np.array(strut.stroke_rate, dtype=float)

    def step(self, strut, requested_force, requested_force_rate):
        """Valve flow command u (B, C) [m^3/s] for the measured strut state and F_r, F_r' (B, C)."""
        measured = self._measured(strut)
        shape = measured[0].shape
        psi, command = np.empty(shape), np.empty(shape)
        _sliding_kernel(self.actuator.params, self.actuator.precharge, self.params, *measured,
                        as_shape(requested_force, shape), as_shape(requested_force_rate, shape), self._previous_rate,
                        psi, command)
        self.macro_variable = psi
        return command

    def rest_force(self, requested_force, stroke):
        """Ideal strut force [N] the closed loop settles to at rest (psi = 0): F_r - a tan(...)."""
        return np.asarray(requested_force, float) - self.barrier(np.asarray(stroke, float))[0]
