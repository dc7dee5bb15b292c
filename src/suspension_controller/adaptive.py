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

from .settings import Setting
from .sliding import SLIDING_SETTINGS, SlidingStrutLaw

ADAPTIVE_SETTINGS = SLIDING_SETTINGS + (
    Setting("adaptive.gain_time", 0.5, "s", "adaptation time constant T_1 of the actuator gain estimate theta1",
            low=0.0, low_open=True),
    Setting("adaptive.offset_time", 0.05, "s", "adaptation time constant T_2 of the actuator offset estimate "
            "theta2", low=0.0, low_open=True),
    Setting("adaptive.leakage", 0.1, "1/s", "sigma-modification rate sigma pulling the estimates towards "
            "(theta1_0, 0)", low=0.0),
    Setting("adaptive.nominal_gain", 1.0, "-", "nominal actuator gain theta1_0 (F_s = F^_s for the ideal "
            "actuator)", low=0.0, low_open=True),
    Setting("adaptive.gain_min", 0.2, "-", "projection: lower bound of theta1 (keeps it positive)", low=0.0,
            low_open=True),
    Setting("adaptive.gain_max", 5.0, "-", "projection: upper bound of theta1", low=0.0, low_open=True),
    Setting("adaptive.offset_max", 5000.0, "N", "projection: bound of abs(theta2)", low=0.0, low_open=True),
    Setting("adaptive.force_scale", 5000.0, "N", "force scale F_n normalising the regressor", low=0.0,
            low_open=True),
)


class AdaptiveStrutLaw(SlidingStrutLaw):
    """Sliding-type strut law on an online estimate of the real force (gain and offset)."""

    SETTINGS = ADAPTIVE_SETTINGS

    def __init__(self, model, settings, period, corners=(0, 1, 2, 3)):
        super().__init__(model, settings, period, corners)
        s = self.settings
        if not s["adaptive.gain_min"] <= s["adaptive.nominal_gain"] <= s["adaptive.gain_max"]:
            raise ValueError("adaptive.nominal_gain must lie in [adaptive.gain_min, adaptive.gain_max]")
        self.gain = None
        self.offset = None

    def reset(self, strut, requested_force=None, requested_force_rate=None):
        """Estimates from the measurement: theta1 = theta1_0, theta2 = F_s - theta1_0 F^_s."""
        super().reset(strut)
        s = self.settings
        ideal = self.actuator.terms(strut)["ideal_force"]
        self.gain = np.full(ideal.shape, s["adaptive.nominal_gain"])
        self.offset = np.clip(np.asarray(strut.strut_force, float) - self.gain * ideal,
                              -s["adaptive.offset_max"], s["adaptive.offset_max"])

    def step(self, strut, requested_force, requested_force_rate):
        """Valve flow command u (B, C) [m^3/s]; updates the estimates by one control period."""
        self._check(strut)
        if self.gain is None or self.gain.shape != np.shape(strut.stroke):
            self.reset(strut)
        s = self.settings
        h = self.period
        terms = self.actuator.terms(strut)
        ideal = terms["ideal_force"]
        scale = s["adaptive.force_scale"]
        estimate = self.gain * ideal + self.offset
        error = (strut.strut_force - estimate) / scale
        sigma = s["adaptive.leakage"]
        gain_rate = (ideal / scale) * error / s["adaptive.gain_time"] - sigma * (self.gain - s["adaptive.nominal_gain"])
        offset_rate = scale * error / s["adaptive.offset_time"] - sigma * self.offset
        gain_next = np.clip(self.gain + h * gain_rate, s["adaptive.gain_min"], s["adaptive.gain_max"])
        offset_next = np.clip(self.offset + h * offset_rate, -s["adaptive.offset_max"], s["adaptive.offset_max"])
        gain_rate = (gain_next - self.gain) / h          # the projected rates, as applied
        offset_rate = (offset_next - self.offset) / h

        rate = self.held_stroke_rate(strut)
        b, db = self.barrier(strut.stroke)
        psi = estimate - requested_force + b
        self.macro_variable = psi
        wanted = ((requested_force_rate - db * rate + self.force_rate_law(psi)
                   - gain_rate * ideal - offset_rate) / self.gain)
        command = self.actuator.flow_for_force_rate(strut, terms, wanted, rate, self.hold)
        self.gain, self.offset = gain_next, offset_next
        return command
