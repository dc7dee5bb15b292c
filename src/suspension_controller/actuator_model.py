"""The controller's own model of the ideal strut (MODEL.md eq. 3 to 9), on measured signals.

From the measured stroke s_c, stroke rate s_c', cylinder pressure p_c and accumulator pressure
p_a it gives the ideal strut force F^_s = (p_c A_c - eta s_c') G, the ratio G and its slope
dG/ds_c, the orifice flow q_a and the oil volume V0 + A_c s_c; and it inverts the cylinder
equation: the valve flow u that makes dF^_s/dt equal a wanted rate. The plant's scalar
formulas (`suspension_plant.geometry`, `.hydraulics`) are reused through a numba loop; only the
inverse of eq. 4 (stroke -> Δz) is new here. All parameters come from the controller's `model`
dict, never from the plant.
"""

import math

import numpy as np
from numba import njit

from suspension_plant.geometry import cylinder_kinematics, design_length, transmission_ratio
from suspension_plant.hydraulics import orifice_flow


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
                 density, transition_pressure, ideal, ratio, slope, q_a):
    l30 = design_length(l1, l2)
    for b in range(stroke.shape[0]):
        for c in range(stroke.shape[1]):
            dz = dz_from_stroke(stroke[b, c], l1, l2)
            _, dl3, d2l3 = cylinder_kinematics(dz, l1, l2)
            g, dg_ddz = transmission_ratio(l30 + stroke[b, c], dl3, d2l3, l1, l2, virtual_work)
            ratio[b, c] = g
            slope[b, c] = dg_ddz / dl3
            ideal[b, c] = (p_c[b, c] * area - eta * stroke_rate[b, c]) * g
            q_a[b, c] = orifice_flow(p_a[b, c] - p_c[b, c], discharge, orifice_area, density, transition_pressure)


class IdealStrutModel:
    """The ideal strut as the controller models it; parameters from the flat `model` dict.

    Reads strut.arm_l1, strut.arm_l2, strut.piston_area, strut.dead_volume, strut.bulk_modulus,
    strut.viscous_friction, strut.transmission and orifice.* (discharge_coefficient, area,
    oil_density, transition_pressure).
    """

    def __init__(self, model):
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

    def terms(self, strut):
        """Model terms at the measured state of `strut` (StrutMeasurement), each (B, C):
        dict with ideal_force F^_s [N], ratio G [-], ratio_slope dG/ds_c [1/m], orifice_flow
        q_a [m^3/s] (accumulator -> cylinder) and volume V0 + A_c s_c [m^3]."""
        shape = strut.stroke.shape
        out = {k: np.empty(shape) for k in ("ideal_force", "ratio", "ratio_slope", "orifice_flow")}
        _strut_terms(np.asarray(strut.stroke, float), np.asarray(strut.stroke_rate, float),
                     np.asarray(strut.cylinder_pressure, float), np.asarray(strut.accumulator_pressure, float),
                     self.l1, self.l2, self.area, self.viscous_friction, self.virtual_work, *self.orifice,
                     out["ideal_force"], out["ratio"], out["ratio_slope"], out["orifice_flow"])
        out["volume"] = self.dead_volume + self.area * strut.stroke
        return out

    def flow_for_force_rate(self, strut, terms, force_rate):
        """Valve flow u [m^3/s] (B, C) that makes dF^_s/dt = force_rate [N/s] (MODEL.md, Lower level).

        dF^_s/dt = (p_c' A_c - eta s_c'') G + F_c (dG/ds_c) s_c', with the stroke acceleration
        s_c'' neglected (it is not measured; its term eta s_c'' G is small with eta = 0.35 N s/m);
        then u = p_c' (V0 + A_c s_c) / beta - q_a + A_c s_c' from the cylinder equation (eq. 8).
        """
        cylinder_force = terms["ideal_force"] / terms["ratio"]
        pressure_rate = ((force_rate - cylinder_force * terms["ratio_slope"] * strut.stroke_rate)
                         / (terms["ratio"] * self.area))
        return (pressure_rate * terms["volume"] / self.bulk_modulus - terms["orifice_flow"]
                + self.area * strut.stroke_rate)
