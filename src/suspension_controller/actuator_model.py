"""The controller's own model of the ideal strut (MODEL.md eq. 3 to 9), on measured signals.

From the measured stroke s_c, stroke rate s_c', cylinder pressure p_c and accumulator pressure
p_a it gives the ideal strut force F^_s = (p_c A_c - eta s_c') G, the ratio G and its slope
dG/ds_c, the orifice flow q_a, its conductance, the accumulator's compliance and the oil volume
V0 + A_c s_c; and it inverts the cylinder equation: the valve flow u that makes dF^_s/dt equal a
wanted rate, either as the continuous law of MODEL.md or for a command held over one control
period (`flow_for_force_rate`). The plant's scalar formulas (`suspension_plant.geometry`,
`.hydraulics`) are reused through a numba loop; only the inverse of eq. 4 (stroke -> Δz) is new
here. All parameters come from the controller's `model` dict, never from the plant.
"""

import math

import numpy as np
from numba import njit

from suspension_plant.geometry import cylinder_kinematics, design_length, transmission_ratio
from suspension_plant.hydraulics import gas_volume, orifice_conductance, orifice_flow


@njit(cache=True)
def dz_from_stroke(stroke, l1, l2):
    """Δz [m] whose cylinder length (eq. 4) is l3 = sqrt(l1^2 + l2^2) + stroke.

    Eq. 4 reads (l3^2 - l1^2 - l2^2) / (2 l1) = w = Δz / sqrt(1 + (Δz/l2)^2), so
    Δz = w / sqrt(1 - (w/l2)^2) for |w| < l2 (the geometric range of the linkage).
    """
    l3 = design_length(l1, l2) + stroke
    r = (l3 * l3 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    r = min(max(r, -0.999999), 0.999999)
    return l2 * r / math.sqrt(1.0 - r * r)


@njit(cache=True)
def _strut_terms(stroke, stroke_rate, p_c, p_a, l1, l2, area, eta, virtual_work, discharge, orifice_area,
                 density, transition_pressure, gas_total, precharge, adiabatic, ideal, ratio, slope, q_a,
                 conductance, compliance):
    l30 = design_length(l1, l2)
    for b in range(stroke.shape[0]):
        for c in range(stroke.shape[1]):
            dz = dz_from_stroke(stroke[b, c], l1, l2)
            _, dl3, d2l3 = cylinder_kinematics(dz, l1, l2)
            g, dg_ddz = transmission_ratio(l30 + stroke[b, c], dl3, d2l3, l1, l2, virtual_work)
            ratio[b, c] = g
            slope[b, c] = dg_ddz / dl3
            ideal[b, c] = (p_c[b, c] * area - eta * stroke_rate[b, c]) * g
            dp = p_a[b, c] - p_c[b, c]
            q_a[b, c] = orifice_flow(dp, discharge, orifice_area, density, transition_pressure)
            conductance[b, c] = orifice_conductance(dp, discharge, orifice_area, density, transition_pressure)
            compliance[b, c] = (gas_volume(p_a[b, c], gas_total, precharge[c], adiabatic)
                                / (adiabatic * p_a[b, c]))


def _hold_factor(x):
    """1 - (1 - exp(-x)) / x, accurate for small x >= 0."""
    small = x < 1e-3
    xs = np.where(small, 1.0, x)
    return np.where(small, x / 2.0 - x * x / 6.0 + x ** 3 / 24.0, (xs + np.expm1(-xs)) / xs)


class IdealStrutModel:
    """The ideal strut as the controller models it, for the given corners; parameters from the
    flat `model` dict.

    Reads strut.arm_l1, strut.arm_l2, strut.piston_area, strut.dead_volume, strut.bulk_modulus,
    strut.viscous_friction, strut.transmission, orifice.* (discharge_coefficient, area,
    oil_density, transition_pressure) and accumulator.* (volume, precharge of these corners,
    adiabatic_index).
    """

    def __init__(self, model, corners=(0, 1, 2, 3)):
        self.corners = tuple(int(c) for c in corners)
        self.l1 = float(model["strut.arm_l1"])
        self.l2 = float(model["strut.arm_l2"])
        self.area = float(model["strut.piston_area"])
        self.dead_volume = float(model["strut.dead_volume"])
        self.bulk_modulus = float(model["strut.bulk_modulus"])
        self.viscous_friction = float(model["strut.viscous_friction"])
        transmission = model.get("strut.transmission", "paper")
        if transmission not in ("paper", "virtual_work"):
            raise ValueError(f"strut.transmission = {transmission!r}: expected 'paper' or 'virtual_work'")
        self.virtual_work = transmission == "virtual_work"
        self.orifice = tuple(float(model[k]) for k in ("orifice.discharge_coefficient", "orifice.area",
                                                       "orifice.oil_density", "orifice.transition_pressure"))
        precharge = np.broadcast_to(np.asarray(model["accumulator.precharge"], dtype=float), (4,))
        self.accumulator = (float(model["accumulator.volume"]), np.ascontiguousarray(precharge[list(self.corners)]),
                            float(model["accumulator.adiabatic_index"]))

    def terms(self, strut):
        """Model terms at the measured state of `strut` (StrutMeasurement), each (B, C):
        dict with ideal_force F^_s [N], ratio G [-], ratio_slope dG/ds_c [1/m], orifice_flow
        q_a [m^3/s] (accumulator -> cylinder), conductance dq_a/d(p_a - p_c) [m^3/(s Pa)],
        accumulator_compliance V_g / (k p_a) [m^3/Pa] and volume V0 + A_c s_c [m^3]."""
        shape = strut.stroke.shape
        names = ("ideal_force", "ratio", "ratio_slope", "orifice_flow", "conductance", "accumulator_compliance")
        out = {k: np.empty(shape) for k in names}
        _strut_terms(np.asarray(strut.stroke, float), np.asarray(strut.stroke_rate, float),
                     np.asarray(strut.cylinder_pressure, float), np.asarray(strut.accumulator_pressure, float),
                     self.l1, self.l2, self.area, self.viscous_friction, self.virtual_work, *self.orifice,
                     *self.accumulator, *(out[k] for k in names))
        out["volume"] = self.dead_volume + self.area * strut.stroke
        return out

    def flow_for_force_rate(self, strut, terms, force_rate, stroke_rate=None, hold=None):
        """Valve flow u [m^3/s] (B, C) that makes dF^_s/dt = force_rate [N/s] (MODEL.md, Lower level).

        dF^_s/dt = (p_c' A_c - eta s_c'') G + F_c (dG/ds_c) s_c', with the stroke acceleration
        s_c'' neglected (it is not measured; its term eta s_c'' G is small with eta = 0.35 N s/m),
        gives the wanted p_c'. Continuous law (hold None), from the cylinder equation (eq. 8):

            u = p_c' (V0 + A_c s_c) / beta - q_a + A_c s_c'

        With hold = h [s], the command held over the coming period h instead makes the pressure
        change by p_c' h at its end, with the orifice and accumulator linearised at the measured
        state (conductance c_o, compliances C_c = (V0 + A_c s_c)/beta and C_a, 1/tau =
        c_o (1/C_c + 1/C_a), r = C_a / (C_a + C_c), phi = h (1 - (1 - exp(-h/tau)) tau / h)):

            v (h - r phi) = C_c p_c' h + (1 - r) phi q_a,     u = v - q_a + A_c s_c'

        which is the continuous law for a slow orifice (h << tau) and u = (C_c + C_a) p_c'
        + A_c s_c' for a fast one (the pumped oil shares itself with the accumulator).
        `stroke_rate` (B, C) replaces the measured s_c' in the law (e.g. its prediction over the
        coming period); default the measured one.
        """
        rate = strut.stroke_rate if stroke_rate is None else stroke_rate
        cylinder_force = terms["ideal_force"] / terms["ratio"]
        pressure_rate = ((force_rate - cylinder_force * terms["ratio_slope"] * rate)
                         / (terms["ratio"] * self.area))
        cyl = terms["volume"] / self.bulk_modulus
        q_a = terms["orifice_flow"]
        if hold is None:
            return pressure_rate * cyl - q_a + self.area * rate
        acc = terms["accumulator_compliance"]
        lam = terms["conductance"] * (1.0 / cyl + 1.0 / acc)
        phi = hold * _hold_factor(lam * hold)
        r = acc / (acc + cyl)
        v = (cyl * pressure_rate * hold + (1.0 - r) * phi * q_a) / (hold - r * phi)
        return v - q_a + self.area * rate
