"""Comparison system [reconstructed]: an adaptive lower level under the same synergetic upper level.

The paper's adaptive regulator (its ref. [16]) is not available. This reconstruction depends,
as that one does, on a parametric actuator model: the real strut force is modelled as

    F_s ~ theta1 F^_s + theta2          (unknown gain and offset of the actuator)

with F^_s the ideal force of the controller's own model, and the two parameters are estimated
online from the load cell, per strut, by a normalised-regressor gradient law with
sigma-modification (leakage) and projection (keeps the gain positive and both bounded). With
F_n the force scale, phi = (F^_s / F_n, 1) and the prediction error
epsilon = (F_s - theta1 F^_s - theta2) / F_n:

    theta1'       = phi1 epsilon / T_1 - sigma (theta1 - theta1_0),   theta1 in [gain_min, gain_max]
    (theta2/F_n)' =      epsilon / T_2 - sigma  theta2 / F_n,          |theta2| <= offset_max

integrated by explicit Euler over the control period, projection by clipping. The control law
is the sliding law's, with the estimated real force in the macro variable (certainty
equivalence) and the known rate of the estimate in its derivative:

    psi = theta1 F^_s + theta2 - F_r + a tan(pi s_c / (2 s_c,max)),    T_L psi' + psi = -T_L K sat(psi/Phi)
    F^_s' (wanted) = (F_r' - a (pi/(2 s_c,max)) sec^2(.) s_c' - psi/T_L - K sat(psi/Phi)
                      - theta1' F^_s - theta2') / theta1

then u from F^_s' exactly as in the sliding law (s_c'' neglected).

Tuning (defaults; not chosen to lose): T_2 = 0.05 s, five times T_L, so the estimate moves
slower than the force loop it feeds yet follows a hysteresis offset within a body period (the
body modes of lambda = 10, 25 have 0.2 s time constants); T_1 = 0.5 s, slower, because the
gain is identifiable only from force excitation and trades off against the offset near a
static load; sigma = 0.1 1/s (10 s leakage), slower than every closed-loop dynamics, only to
keep the estimates bounded without excitation; gain in [0.2, 5]. F_n = 5000 N, the order of a
corner's static load, makes both regressor entries O(1). At rest (constant signals, F_s = F^_s)
the estimates settle at (theta1_0, 0), so the closed loop rests where the sliding law does.

Reset initialises theta1 = theta1_0 and theta2 = F_s - theta1_0 F^_s from the measurement, so the
estimated force equals the load cell's at take-over (no jump).
"""

import numpy as np

from suspension_params import POSITIVE
from suspension_plant.jit import njit

from .actuator_model import as_shape, held_flow, strut_terms
from .settings import setting
from .sliding import HOLD, SLIDING_SETTINGS, SlidingStrutLaw, measured_strut, sliding_demand

ADAPTIVE_SETTINGS = SLIDING_SETTINGS + (
    setting("adaptive.gain_time", 0.5, "s", "adaptation time constant T_1 of the actuator gain estimate theta1",
            **POSITIVE),
    setting("adaptive.offset_time", 0.05, "s", "adaptation time constant T_2 of the actuator offset estimate "
            "theta2", **POSITIVE),
    setting("adaptive.leakage", 0.1, "1/s", "sigma-modification rate sigma pulling the estimates towards "
            "(theta1_0, 0)", min=0.0),
    setting("adaptive.nominal_gain", 1.0, "", "nominal actuator gain theta1_0 (F_s = F^_s for the ideal "
            "actuator)", **POSITIVE),
    setting("adaptive.gain_min", 0.2, "", "projection: lower bound of theta1 (keeps it positive)", **POSITIVE),
    setting("adaptive.gain_max", 5.0, "", "projection: upper bound of theta1", **POSITIVE),
    setting("adaptive.offset_max", 5000.0, "N", "projection: bound of abs(theta2)", **POSITIVE),
    setting("adaptive.force_scale", 5000.0, "N", "force scale F_n normalising the regressor", **POSITIVE),
)


#: indices of `AdaptiveStrutLaw.estimator`, the estimator's constants as one float vector for the kernels
(PERIOD, GAIN_TIME, OFFSET_TIME, LEAKAGE, NOMINAL_GAIN, GAIN_MIN, GAIN_MAX, OFFSET_MAX, FORCE_SCALE,
 N_ESTIMATOR_PARAMS) = range(10)


@njit(cache=True)
def estimator_step(e, ideal, estimate, strut_force, gain, offset):
    """(theta1, theta2) of one strut one period on, projected, from (gain theta1, offset theta2 [N])
    with the model's ideal force F^_s [N], the estimated force theta1 F^_s + theta2 [N] and the load
    cell's F_s [N]; `e` the estimator's constants."""
    scale = e[FORCE_SCALE]
    error = (strut_force - estimate) / scale
    gain_rate = (ideal / scale) * error / e[GAIN_TIME] - e[LEAKAGE] * (gain - e[NOMINAL_GAIN])
    offset_rate = scale * error / e[OFFSET_TIME] - e[LEAKAGE] * offset
    h = e[PERIOD]
    return (min(max(gain + h * gain_rate, e[GAIN_MIN]), e[GAIN_MAX]),
            min(max(offset + h * offset_rate, -e[OFFSET_MAX]), e[OFFSET_MAX]))


@njit(cache=True)
def _adaptive_kernel(model, precharge, law, e, stroke, stroke_rate, cylinder_pressure, accumulator_pressure,
                     strut_force, requested_force, requested_force_rate, previous_rate, gain, offset, psi, command):
    """One tick of the adaptive law at every strut (b, c).

    model (actuator_model.N_PARAMS,), precharge (C,): the controller's strut model; law
    (sliding.N_PARAMS,): the sliding law's constants; e (N_ESTIMATOR_PARAMS,): the estimator's;
    the measurement (load cell F_s included), F_r and F_r' (B, C). Writes the macro variable psi
    [N] and the valve flow command [m^3/s] (B, C); moves the estimates gain theta1 and offset
    theta2 [N] (B, C) one period on and sets previous_rate (B, C) to the measured stroke rate.
    """
    h = e[PERIOD]
    for b in range(stroke.shape[0]):
        for c in range(stroke.shape[1]):
            terms, rate = measured_strut(model, precharge, law, stroke, stroke_rate, cylinder_pressure,
                                         accumulator_pressure, previous_rate, b, c)
            ideal, theta1, theta2 = terms[0], gain[b, c], offset[b, c]
            estimate = theta1 * ideal + theta2
            gain[b, c], offset[b, c] = estimator_step(e, ideal, estimate, strut_force[b, c], theta1, theta2)
            gain_rate = (gain[b, c] - theta1) / h          # the projected rates, as applied
            offset_rate = (offset[b, c] - theta2) / h
            psi[b, c], wanted = sliding_demand(law, estimate, stroke[b, c], rate,
                                               requested_force[b, c], requested_force_rate[b, c])
            command[b, c] = held_flow(model, terms, (wanted - gain_rate * ideal - offset_rate) / theta1, rate,
                                      law[HOLD])


@njit(cache=True)
def _adaptive_reset_kernel(model, precharge, e, stroke, stroke_rate, cylinder_pressure, accumulator_pressure,
                           strut_force, gain, offset):
    """Estimates (B, C) from the measurement (B, C): theta1 = theta1_0, theta2 = F_s - theta1_0 F^_s
    (projected)."""
    for b in range(stroke.shape[0]):
        for c in range(stroke.shape[1]):
            ideal = strut_terms(model, precharge[c], stroke[b, c], stroke_rate[b, c], cylinder_pressure[b, c],
                                accumulator_pressure[b, c])[0]
            gain[b, c] = e[NOMINAL_GAIN]
            offset[b, c] = min(max(strut_force[b, c] - e[NOMINAL_GAIN] * ideal, -e[OFFSET_MAX]), e[OFFSET_MAX])


class AdaptiveStrutLaw(SlidingStrutLaw):
    """Sliding-type strut law on an online estimate of the real force (gain and offset).

    Its state: the stroke-rate memory and the estimates `gain` theta1 and `offset` theta2 [N]
    (B, C). One tick is `_adaptive_kernel`.
    """

    SETTINGS = ADAPTIVE_SETTINGS

    def __init__(self, model, settings, period, corners=(0, 1, 2, 3)):
        super().__init__(model, settings, period, corners)
        s = self.settings
        if not s["adaptive.gain_min"] <= s["adaptive.nominal_gain"] <= s["adaptive.gain_max"]:
            raise ValueError("adaptive.nominal_gain must lie in [adaptive.gain_min, adaptive.gain_max]")
        self.estimator = np.empty(N_ESTIMATOR_PARAMS)
        self.estimator[PERIOD] = self.period
        for index, key in ((GAIN_TIME, "adaptive.gain_time"), (OFFSET_TIME, "adaptive.offset_time"),
                           (LEAKAGE, "adaptive.leakage"), (NOMINAL_GAIN, "adaptive.nominal_gain"),
                           (GAIN_MIN, "adaptive.gain_min"), (GAIN_MAX, "adaptive.gain_max"),
                           (OFFSET_MAX, "adaptive.offset_max"), (FORCE_SCALE, "adaptive.force_scale")):
            self.estimator[index] = s[key]
        self.gain = None
        self.offset = None

    def reset(self, strut, requested_force=None, requested_force_rate=None):
        """Estimates from the measurement: theta1 = theta1_0, theta2 = F_s - theta1_0 F^_s."""
        super().reset(strut)
        measured = self._measured(strut)
        shape = measured[0].shape
        self.gain, self.offset = np.empty(shape), np.empty(shape)
        _adaptive_reset_kernel(self.actuator.params, self.actuator.precharge, self.estimator, *measured,
                               as_shape(strut.strut_force, shape), self.gain, self.offset)

    def step(self, strut, requested_force, requested_force_rate):
        """Valve flow command u (B, C) [m^3/s]; updates the estimates by one control period."""
        self._check(strut)
        if self.gain is None or self.gain.shape != np.shape(strut.stroke):
            self.reset(strut)
        measured = self._measured(strut)
        shape = measured[0].shape
        psi, command = np.empty(shape), np.empty(shape)
        _adaptive_kernel(self.actuator.params, self.actuator.precharge, self.params, self.estimator, *measured,
                         as_shape(strut.strut_force, shape), as_shape(requested_force, shape),
                         as_shape(requested_force_rate, shape), self._previous_rate, self.gain, self.offset, psi,
                         command)
        self.macro_variable = psi
        return command
