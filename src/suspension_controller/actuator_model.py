"""The controller's own model of the ideal strut (docs/model.md eq. 3 to 9), on measured signals.

From the measured stroke s_c, stroke rate s_c', cylinder pressure p_c and accumulator pressure
p_a it gives the ideal strut force F^_s = (p_c A_c - eta s_c') G, the ratio G and its slope
dG/ds_c, the orifice flow q_a, its conductance, the accumulator's compliance and the oil volume
V0 + A_c s_c (`strut_terms`); and it inverts the cylinder equation: the valve flow u that makes
dF^_s/dt equal a wanted rate, either as the continuous law (docs/model.md) or for a command held over
one control period (`held_flow`). The plant's scalar formulas (`suspension_plant.geometry`,
`.hydraulics`) are reused; only the inverse of eq. 4 (stroke -> Δz) is new here. All parameters
come from the controller's `model` dict, never from the plant.

`strut_terms` and `held_flow` are scalar numba functions, so that a strut law's kernel evaluates
its whole tick in one compiled loop over (B, C); `IdealStrutModel.terms` and
`.flow_for_force_rate` are the same two functions over arrays, for laws written in numpy (the
template) and the tests. Every (b, c) element is computed alone, so a one-corner instance gives
exactly the column of the four-corner one.
"""

import math

import numpy as np

from suspension_plant.geometry import cylinder_kinematics, design_length, transmission_ratio
from suspension_plant.hydraulics import gas_volume, orifice_conductance, orifice_flow
from suspension_plant.jit import njit

#: indices of `IdealStrutModel.params`, the model's constants as one float vector for the kernels
(L1, L2, PISTON_AREA, DEAD_VOLUME, BULK_MODULUS, VISCOUS_FRICTION, VIRTUAL_WORK, DISCHARGE, ORIFICE_AREA,
 OIL_DENSITY, TRANSITION_PRESSURE, GAS_TOTAL, ADIABATIC_INDEX, N_PARAMS) = range(14)

#: names of the model terms, in the order `strut_terms` returns them
TERM_NAMES = ("ideal_force", "ratio", "ratio_slope", "orifice_flow", "conductance", "accumulator_compliance",
              "volume")


def as_shape(values, shape):
    """`values` as a float array of `shape` for a kernel (a view where numpy allows; broadcast if
    needed, ValueError if it does not broadcast)."""
    values = np.asarray(values, dtype=float)
    return values if values.shape == shape else np.broadcast_to(values, shape)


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
def strut_terms(p, precharge, stroke, stroke_rate, p_c, p_a):
    """Model terms of one strut at its measured state (scalars; `p` the model's params, `precharge`
    its corner's accumulator precharge [Pa]), in the order of `TERM_NAMES`: ideal force F^_s [N],
    ratio G [-], ratio slope dG/ds_c [1/m], orifice flow q_a [m^3/s] (accumulator -> cylinder),
    conductance dq_a/d(p_a - p_c) [m^3/(s Pa)], accumulator compliance V_g / (k p_a) [m^3/Pa] and
    oil volume V0 + A_c s_c [m^3]."""
    l1, l2 = p[L1], p[L2]
    dz = dz_from_stroke(stroke, l1, l2)
    _, dl3, d2l3 = cylinder_kinematics(dz, l1, l2)
    g, dg_ddz = transmission_ratio(design_length(l1, l2) + stroke, dl3, d2l3, l1, l2, p[VIRTUAL_WORK] != 0.0)
    ideal = (p_c * p[PISTON_AREA] - p[VISCOUS_FRICTION] * stroke_rate) * g
    dp = p_a - p_c
    orifice = (p[DISCHARGE], p[ORIFICE_AREA], p[OIL_DENSITY], p[TRANSITION_PRESSURE])
    compliance = gas_volume(p_a, p[GAS_TOTAL], precharge, p[ADIABATIC_INDEX]) / (p[ADIABATIC_INDEX] * p_a)
    return (ideal, g, dg_ddz / dl3, orifice_flow(dp, *orifice), orifice_conductance(dp, *orifice), compliance,
            p[DEAD_VOLUME] + p[PISTON_AREA] * stroke)


@njit(cache=True)
def hold_factor(x):
    """1 - (1 - exp(-x)) / x, accurate for small x >= 0."""
    if x < 1e-3:
        return x / 2.0 - x * x / 6.0 + x ** 3 / 24.0
    return (x + math.expm1(-x)) / x


@njit(cache=True)
def held_flow(p, terms, force_rate, stroke_rate, hold):
    """Valve flow u [m^3/s] of one strut that makes dF^_s/dt = force_rate [N/s] (docs/model.md).

    `terms` is the strut's `strut_terms`; `stroke_rate` [m/s] the one the law is computed for
    (the measured one or its prediction over the coming period); `hold` [s] the held period, or
    0 for the continuous law.

    dF^_s/dt = (p_c' A_c - eta s_c'') G + F_c (dG/ds_c) s_c', with the stroke acceleration
    s_c'' neglected (it is not measured; its term eta s_c'' G is small with eta = 0.35 N s/m),
    gives the wanted p_c'. Continuous law (hold 0), from the cylinder equation (eq. 8):

        u = p_c' (V0 + A_c s_c) / beta - q_a + A_c s_c'

    With hold = h > 0, the command held over the coming period h instead makes the pressure
    change by p_c' h at its end, with the orifice and accumulator linearised at the measured
    state (conductance c_o, compliances C_c = (V0 + A_c s_c)/beta and C_a, 1/tau =
    c_o (1/C_c + 1/C_a), r = C_a / (C_a + C_c), phi = h (1 - (1 - exp(-h/tau)) tau / h)):

        v (h - r phi) = C_c p_c' h + (1 - r) phi q_a,     u = v - q_a + A_c s_c'

    which is the continuous law for a slow orifice (h << tau) and u = (C_c + C_a) p_c'
    + A_c s_c' for a fast one (the pumped oil shares itself with the accumulator).
    """
    ideal, ratio, slope, q_a, conductance, acc, volume = terms
    area = p[PISTON_AREA]
    cylinder_force = ideal / ratio
    pressure_rate = (force_rate - cylinder_force * slope * stroke_rate) / (ratio * area)
    cyl = volume / p[BULK_MODULUS]
    if hold <= 0.0:
        return pressure_rate * cyl - q_a + area * stroke_rate
    lam = conductance * (1.0 / cyl + 1.0 / acc)
    phi = hold * hold_factor(lam * hold)
    r = acc / (acc + cyl)
    v = (cyl * pressure_rate * hold + (1.0 - r) * phi * q_a) / (hold - r * phi)
    return v - q_a + area * stroke_rate


@njit(cache=True)
def _terms_kernel(p, precharge, stroke, stroke_rate, p_c, p_a, out):
    """out (7, B, C) <- `strut_terms` of every strut of the measurement arrays (B, C)."""
    for b in range(stroke.shape[0]):
        for c in range(stroke.shape[1]):
            terms = strut_terms(p, precharge[c], stroke[b, c], stroke_rate[b, c], p_c[b, c], p_a[b, c])
            for k in range(len(terms)):
                out[k, b, c] = terms[k]


@njit(cache=True)
def _flow_kernel(p, terms, force_rate, stroke_rate, hold, out):
    """out (B, C) <- `held_flow` for terms (7, B, C), force_rate and stroke_rate (B, C)."""
    for b in range(out.shape[0]):
        for c in range(out.shape[1]):
            t = terms[:, b, c]
            out[b, c] = held_flow(p, (t[0], t[1], t[2], t[3], t[4], t[5], t[6]), force_rate[b, c],
                                  stroke_rate[b, c], hold)


class IdealStrutModel:
    """The ideal strut as the controller models it, for the given corners; parameters from the
    flat `model` dict.

    Reads strut.arm_l1, strut.arm_l2, strut.piston_area, strut.dead_volume, strut.bulk_modulus,
    strut.viscous_friction, strut.transmission, orifice.* (discharge_coefficient, area,
    oil_density, transition_pressure) and accumulator.* (volume, precharge of these corners,
    adiabatic_index). `params` (N_PARAMS,) and `precharge` (C,) are what the kernels read.
    """

    def __init__(self, model, corners=(0, 1, 2, 3)):
        self.corners = tuple(int(c) for c in corners)
        transmission = model.get("strut.transmission", "paper")
        if transmission not in ("paper", "virtual_work"):
            raise ValueError(f"strut.transmission = {transmission!r}: expected 'paper' or 'virtual_work'")
        p = np.empty(N_PARAMS)
        for index, key in ((L1, "strut.arm_l1"), (L2, "strut.arm_l2"), (PISTON_AREA, "strut.piston_area"),
                           (DEAD_VOLUME, "strut.dead_volume"), (BULK_MODULUS, "strut.bulk_modulus"),
                           (VISCOUS_FRICTION, "strut.viscous_friction"),
                           (DISCHARGE, "orifice.discharge_coefficient"), (ORIFICE_AREA, "orifice.area"),
                           (OIL_DENSITY, "orifice.oil_density"), (TRANSITION_PRESSURE, "orifice.transition_pressure"),
                           (GAS_TOTAL, "accumulator.volume"), (ADIABATIC_INDEX, "accumulator.adiabatic_index")):
            p[index] = float(model[key])
        p[VIRTUAL_WORK] = float(transmission == "virtual_work")
        self.params = p
        precharge = np.broadcast_to(np.asarray(model["accumulator.precharge"], dtype=float), (4,))
        self.precharge = np.ascontiguousarray(precharge[list(self.corners)])

    def terms(self, strut):
        """Model terms at the measured state of `strut` (StrutMeasurement), each (B, C): dict
        keyed by `TERM_NAMES` (see `strut_terms`)."""
        shape = np.shape(strut.stroke)
        out = np.empty((len(TERM_NAMES),) + shape)
        _terms_kernel(self.params, self.precharge, *(as_shape(a, shape) for a in (
            strut.stroke, strut.stroke_rate, strut.cylinder_pressure, strut.accumulator_pressure)), out)
        return dict(zip(TERM_NAMES, out))

    def flow_for_force_rate(self, strut, terms, force_rate, stroke_rate=None, hold=None):
        """Valve flow u [m^3/s] (B, C) that makes dF^_s/dt = force_rate [N/s] (`held_flow`), with
        `terms` from `terms(strut)`; `stroke_rate` (B, C) replaces the measured s_c' in the law
        (e.g. its prediction over the coming period); `hold` [s] the held period, None for the
        continuous law."""
        shape = np.shape(strut.stroke)
        rate = strut.stroke_rate if stroke_rate is None else stroke_rate
        out = np.empty(shape)
        _flow_kernel(self.params, np.array([as_shape(terms[k], shape) for k in TERM_NAMES]),
                     as_shape(force_rate, shape), as_shape(rate, shape),
                     0.0 if hold is None else float(hold), out)
        return out
