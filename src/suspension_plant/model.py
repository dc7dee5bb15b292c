"""The plant's right-hand side: body (eq. 1, 2), four wheels, struts, tyres (docs/model.md).

State vector x (N_STATE,), core signs (z up, roll left side up, pitch front up):
    HEAVE, ROLL, PITCH               z_s [m], theta [rad], phi [rad]
    HEAVE_RATE, ROLL_RATE, PITCH_RATE
    WHEEL_Z + i, WHEEL_V + i         z_us,i [m], its rate [m/s]
    CYL_P + i, ACC_P + i             p_c,i, p_a,i [Pa]
    HYST + i                         Bouc-Wen state h_i [N]
    CAVITY + i                       cavity volume V_cav,i [m^3] (0 while the oil column is closed)
Outputs y (N_OUT,): what a car's sensors give, laid out by the names below.
"""

import math

import numpy as np

from . import parameters as P
from .actuator import bump_stop_force, hysteresis_rate, real_strut_force
from .geometry import cylinder_kinematics, design_length, mount_height, transmission_ratio
from .hydraulics import (
    accumulator_pressure_rate,
    cavity_inflow,
    column_closed,
    cylinder_pressure_rate,
    excess_pressure,
    oil_column,
    orifice_flow,
)
from .jit import njit
from .tyre import tyre_force

# Reassociation and contraction only: the NaN and infinity checks must survive optimisation.
FAST = {"reassoc", "contract", "arcp", "nsz"}

HEAVE, ROLL, PITCH, HEAVE_RATE, ROLL_RATE, PITCH_RATE = range(6)
WHEEL_Z, WHEEL_V, CYL_P, ACC_P, HYST, CAVITY = 6, 10, 14, 18, 22, 26
N_STATE = 30
STATE_NAMES = (("heave", "roll", "pitch", "heave_rate", "roll_rate", "pitch_rate")
               + tuple(f"{v}[{i}]" for v in ("wheel_z", "wheel_v", "p_c", "p_a", "h", "v_cav") for i in range(4)))

# outputs: body scalars, then blocks of four (one per corner)
(Y_HEAVE, Y_ROLL, Y_PITCH, Y_HEAVE_RATE, Y_ROLL_RATE, Y_PITCH_RATE,
 Y_HEAVE_ACC, Y_ROLL_ACC, Y_PITCH_ACC) = range(9)
CORNER_OUTPUTS = ("stroke", "stroke_rate", "p_c", "p_a", "ideal_force", "strut_force",
                  "tyre_force", "road", "valve_flow", "wheel_z", "wheel_acc", "bump_force")
(Y_STROKE, Y_STROKE_RATE, Y_CYL_P, Y_ACC_P, Y_IDEAL_FORCE, Y_STRUT_FORCE, Y_TYRE_FORCE, Y_ROAD,
 Y_VALVE_FLOW, Y_WHEEL_Z, Y_WHEEL_ACC, Y_BUMP_FORCE) = range(9, 9 + 4 * len(CORNER_OUTPUTS), 4)
N_OUT = 9 + 4 * len(CORNER_OUTPUTS)


# per-corner intermediate values kept between the two passes of `derivatives`, and the ideal
# force rate dF^_s/dt it leaves for the integrator (the hysteresis is stiff when that is large)
W_DZ_RATE, W_DL3, W_D2L3, W_RATIO, W_DRATIO, W_CYL_FORCE, W_FORCE_RATE = range(7)
N_WORK = 7


@njit(cache=True, fastmath=FAST)
def derivatives(x, u, road, road_rate, p, static_force, dx, y, w):
    """Fill dx (N_STATE,) with dx/dt and y (N_OUT,) with the outputs at state x.

    u (4,) applied valve flow [m^3/s]; road, road_rate (4,) z_r [m] and its rate [m/s];
    p the parameter vector (parameters.SIZE,); static_force (4,) the ideal strut force at the
    initial equilibrium [N], the origin of the hysteresis (docs/model.md eq. 15); w (N_WORK, 4) scratch.
    """
    l1 = p[P.L1]
    l2 = p[P.L2]
    l30 = design_length(l1, l2)
    area = p[P.PISTON_AREA]
    friction = p[P.VISCOUS_FRICTION]
    virtual_work = p[P.VIRTUAL_WORK] > 0.5
    heave, roll, pitch = x[HEAVE], x[ROLL], x[PITCH]
    heave_rate, roll_rate, pitch_rate = x[HEAVE_RATE], x[ROLL_RATE], x[PITCH_RATE]
    sin_roll, cos_roll = math.sin(roll), math.cos(roll)
    sin_pitch, cos_pitch = math.sin(pitch), math.cos(pitch)

    sum_f = 0.0
    sum_fy = 0.0
    sum_fx = 0.0
    for i in range(4):
        xi = p[P.CORNER_X + i]
        yi = p[P.CORNER_Y + i]
        dz = heave + xi * sin_pitch + yi * sin_roll - x[WHEEL_Z + i]
        dz_rate = heave_rate + xi * cos_pitch * pitch_rate + yi * cos_roll * roll_rate - x[WHEEL_V + i]
        l3, dl3, d2l3 = cylinder_kinematics(dz, l1, l2)
        stroke = l3 - l30
        stroke_rate = dl3 * dz_rate
        ratio, dratio = transmission_ratio(l3, dl3, d2l3, l1, l2, virtual_work)
        p_c = x[CYL_P + i]
        cavity = x[CAVITY + i]
        # the volume only off the closed branch: computed ahead, it changes the fast-math code (and
        # the last bits) of runs that never cavitate
        if not column_closed(p_c, cavity, p[P.CAVITATION_PRESSURE]):
            p_c, cavity = oil_column(p_c, cavity, p[P.DEAD_VOLUME] + area * stroke,
                                     p[P.CAVITATION_PRESSURE], p[P.BULK_MODULUS])
        cyl_force = p_c * area - friction * stroke_rate
        ideal = cyl_force * ratio
        bump = bump_stop_force(stroke, stroke_rate, p[P.STROKE_MAX], p[P.BUMP_STIFFNESS], p[P.BUMP_DAMPING])
        strut = real_strut_force(ideal, static_force[i], x[HYST + i], p[P.MU1], p[P.MU2]) + bump * ratio
        tyre = tyre_force(road[i] - x[WHEEL_Z + i], road_rate[i] - x[WHEEL_V + i], p[P.TYRE_WIDTH],
                          p[P.TYRE_RADIUS], p[P.TYRE_PRESSURE], p[P.TYRE_VOLUME], p[P.TYRE_DAMPING])
        q_a = orifice_flow(x[ACC_P + i] - p_c, p[P.DISCHARGE], p[P.ORIFICE_AREA], p[P.DENSITY],
                           p[P.TRANSITION_PRESSURE])
        dx[WHEEL_Z + i] = x[WHEEL_V + i]
        dx[WHEEL_V + i] = (tyre - strut) / p[P.WHEEL_MASS] - p[P.GRAVITY]
        if cavity > 0.0:  # the pressure is held at p_v while the cavity takes the volume the oil cannot fill
            dx[CYL_P + i] = 0.0
            dx[CAVITY + i] = area * stroke_rate - cavity_inflow(u[i] + q_a, cavity, p[P.DEAD_VOLUME] + area * stroke)
        else:
            dx[CYL_P + i] = cylinder_pressure_rate(u[i] + q_a, stroke_rate, stroke, area, p[P.DEAD_VOLUME],
                                                   p[P.BULK_MODULUS])
            dx[CAVITY + i] = 0.0
        dx[ACC_P + i] = accumulator_pressure_rate(x[ACC_P + i], q_a, p[P.GAS_VOLUME], p[P.PRECHARGE + i],
                                                  p[P.ADIABATIC])
        sum_f += strut
        sum_fy += yi * strut
        sum_fx += xi * strut
        w[W_DZ_RATE, i] = dz_rate
        w[W_DL3, i] = dl3
        w[W_D2L3, i] = d2l3
        w[W_RATIO, i] = ratio
        w[W_DRATIO, i] = dratio
        w[W_CYL_FORCE, i] = cyl_force
        y[Y_STROKE + i] = stroke
        y[Y_STROKE_RATE + i] = stroke_rate
        y[Y_CYL_P + i] = p_c
        y[Y_ACC_P + i] = x[ACC_P + i]
        y[Y_IDEAL_FORCE + i] = ideal
        y[Y_STRUT_FORCE + i] = strut
        y[Y_TYRE_FORCE + i] = tyre
        y[Y_ROAD + i] = road[i]
        y[Y_VALVE_FLOW + i] = u[i]
        y[Y_WHEEL_Z + i] = x[WHEEL_Z + i]
        y[Y_WHEEL_ACC + i] = dx[WHEEL_V + i]
        y[Y_BUMP_FORCE + i] = bump

    heave_acc = sum_f / p[P.BODY_MASS] - p[P.GRAVITY]
    roll_acc = cos_roll * sum_fy / p[P.ROLL_INERTIA]
    pitch_acc = cos_pitch * sum_fx / p[P.PITCH_INERTIA]
    dx[HEAVE] = heave_rate
    dx[ROLL] = roll_rate
    dx[PITCH] = pitch_rate
    dx[HEAVE_RATE] = heave_acc
    dx[ROLL_RATE] = roll_acc
    dx[PITCH_RATE] = pitch_acc

    # The hysteresis is driven by dF^_s/dt, which needs the stroke acceleration, hence the
    # body and wheel accelerations above: a second pass over the corners.
    for i in range(4):
        mount_acc = (heave_acc + p[P.CORNER_X + i] * (cos_pitch * pitch_acc - sin_pitch * pitch_rate * pitch_rate)
                     + p[P.CORNER_Y + i] * (cos_roll * roll_acc - sin_roll * roll_rate * roll_rate))
        dz_rate = w[W_DZ_RATE, i]
        stroke_acc = w[W_D2L3, i] * dz_rate * dz_rate + w[W_DL3, i] * (mount_acc - dx[WHEEL_V + i])
        ideal_rate = ((dx[CYL_P + i] * area - friction * stroke_acc) * w[W_RATIO, i]
                      + w[W_CYL_FORCE, i] * w[W_DRATIO, i] * dz_rate)
        dx[HYST + i] = hysteresis_rate(x[HYST + i], ideal_rate, p[P.GAMMA], p[P.ALPHA], p[P.EXPONENT])
        w[W_FORCE_RATE, i] = ideal_rate

    y[Y_HEAVE] = heave
    y[Y_ROLL] = roll
    y[Y_PITCH] = pitch
    y[Y_HEAVE_RATE] = heave_rate
    y[Y_ROLL_RATE] = roll_rate
    y[Y_PITCH_RATE] = pitch_rate
    y[Y_HEAVE_ACC] = heave_acc
    y[Y_ROLL_ACC] = roll_acc
    y[Y_PITCH_ACC] = pitch_acc


@njit(cache=True)
def _cylinder_volume(x, p, i):
    """Oil-side volume V0 + A_c s_c [m^3] of corner i's cylinder at state x."""
    dz = mount_height(x[HEAVE], x[ROLL], x[PITCH], p[P.CORNER_X + i], p[P.CORNER_Y + i]) - x[WHEEL_Z + i]
    stroke = cylinder_kinematics(dz, p[P.L1], p[P.L2])[0] - design_length(p[P.L1], p[P.L2])
    return p[P.DEAD_VOLUME] + p[P.PISTON_AREA] * stroke


@njit(cache=True)
def settle_cavities(x, p):
    """Write each corner's (p_c, V_cav) of state x back on the model's branches, in place.

    A step of the integrator ends anywhere on the line of equal excess pressure (`oil_column`);
    this keeps the stored pair what it means, p_c >= p_v with V_cav = 0 or p_c = p_v with
    V_cav > 0, without moving the state the dynamics see.
    """
    for i in range(4):
        if not column_closed(x[CYL_P + i], x[CAVITY + i], p[P.CAVITATION_PRESSURE]):
            x[CYL_P + i], x[CAVITY + i] = oil_column(x[CYL_P + i], x[CAVITY + i], _cylinder_volume(x, p, i),
                                                     p[P.CAVITATION_PRESSURE], p[P.BULK_MODULUS])


@njit(cache=True)
def column_excess(x, p, i):
    """Excess pressure e [Pa] of corner i's oil column at state x (`oil_column`): >= 0 closed."""
    return excess_pressure(x[CYL_P + i], x[CAVITY + i], _cylinder_volume(x, p, i), p[P.CAVITATION_PRESSURE],
                           p[P.BULK_MODULUS])


@njit(cache=True)
def column_switch(x0, x1, p):
    """(theta, corner): the fraction theta in (0, 1) of a step from state x0 to x1 at which the
    first oil column opens or closes (its excess pressure e changes sign), by linear
    interpolation of e, and that column's corner; (1.0, -1) if none does."""
    theta = 1.0
    corner = -1
    p_v = p[P.CAVITATION_PRESSURE]
    for i in range(4):
        if column_closed(x0[CYL_P + i], x0[CAVITY + i], p_v) and column_closed(x1[CYL_P + i], x1[CAVITY + i], p_v):
            continue
        e0 = column_excess(x0, p, i)
        e1 = column_excess(x1, p, i)
        if (e0 >= 0.0) != (e1 >= 0.0):
            t = e0 / (e0 - e1)
            if 0.0 < t < theta:
                theta = t
                corner = i
    return theta, corner


def rhs(x, u, road, road_rate, p, static_force):
    """dx/dt as a new array, for reference integrators and linearisation (slow path)."""
    dx = np.empty(N_STATE)
    derivatives(np.ascontiguousarray(x, dtype=float), u, road, road_rate, p, static_force, dx,
                np.empty(N_OUT), np.empty((N_WORK, 4)))
    return dx


def outputs(x, u, road, road_rate, p, static_force):
    """Outputs y (N_OUT,) at state x (slow path)."""
    y = np.empty(N_OUT)
    derivatives(np.ascontiguousarray(x, dtype=float), u, road, road_rate, p, static_force,
                np.empty(N_STATE), y, np.empty((N_WORK, 4)))
    return y
