"""Cylinder, orifice and accumulator (docs/model.md eq. 6, 8, 9, 10), and cavitation in the cylinder.

Cavitation is the discrete vapour cavity model of water-hammer codes (Wylie, Streeter & Suo,
"Fluid Transients in Systems", Prentice Hall 1993, pp. 66-69; Bergant, Simpson & Tijsseling,
"Water hammer with column separation: a historical review", J. Fluids Struct. 22 (2006) 135-171),
lumped into the one oil volume of each cylinder: the pressure cannot fall below the cavitation
pressure p_v (`strut.cavitation_pressure`); while it is held there, the volume the oil cannot
follow opens a cavity, V_cav' = -(u + q_a - A_c s_c') with V_cav >= 0, and the column closes again
when V_cav returns to 0, the pressure then building from p_v by eq. 8. p_v stands for both vapour
and gas release: dissolved air coming out of solution is taken as instantaneous, and reabsorbed
as soon as the column closes. A cylinder whose cavity fills its whole volume is empty: its ports
pass no more oil out of it (`cavity_inflow`; a valve that keeps draining it draws vapour, which
the model does not follow).

p_c is an absolute pressure, as is p_a: the accumulator's adiabatic gas law (eq. 10) only holds
in absolute pressure and the orifice (eq. 9) compares p_c with p_a directly; hence p_v is absolute
too (a few kPa), and eq. 6 counts no atmosphere on the rod side.

Chosen over the other lumped model of hydraulic simulators, a mixture bulk modulus that falls with
pressure as entrained air expands (Simscape's Constant Volume and Variable Hydraulic Chamber
blocks, "an approximate model of cavitation" in their documentation), because that one changes the oil
stiffness at every pressure (by 10 to 15 % at the paper preset's static pressures with Simscape's
default 0.5 % of air) and so every run that never cavitates, and because its pressure only tends
to zero, which a fixed step overshoots; the floor leaves the equations of a run that never
cavitates as they were and keeps the right-hand side continuous (see `oil_column`).
"""

import math

from .jit import njit


@njit(cache=True)
def orifice_flow(dp, discharge_coefficient, area, density, transition_pressure):
    """Flow from accumulator to cylinder q_a [m^3/s] for Δp = p_a - p_c [Pa] (eq. 9).

    Simscape's Fixed Orifice law: laminar below about p_cr, turbulent (sqrt) above.
    """
    k = discharge_coefficient * area * math.sqrt(2.0 / density)
    return k * dp / math.sqrt(math.sqrt(dp * dp + transition_pressure * transition_pressure))


@njit(cache=True)
def orifice_conductance(dp, discharge_coefficient, area, density, transition_pressure):
    """dq_a/dΔp [m^3/(s Pa)] of `orifice_flow`."""
    k = discharge_coefficient * area * math.sqrt(2.0 / density)
    s = dp * dp + transition_pressure * transition_pressure
    return k * (s - 0.5 * dp * dp) / (s * math.sqrt(math.sqrt(s)))


@njit(cache=True)
def cylinder_pressure_rate(flow_in, stroke_rate, stroke, piston_area, dead_volume, bulk_modulus):
    """dp_c/dt [Pa/s] of the single-acting cylinder (eq. 8); flow_in = u + q_a [m^3/s]."""
    return bulk_modulus * (flow_in - piston_area * stroke_rate) / (dead_volume + piston_area * stroke)


@njit(cache=True)
def column_closed(p_c, cavity, cavitation_pressure):
    """True if the stored pair (p_c, V_cav) is a closed column as it stands (V_cav = 0, p_c >= p_v):
    then p_c is the pressure and `oil_column` is not needed."""
    return cavity == 0.0 and p_c >= cavitation_pressure


@njit(cache=True)
def excess_pressure(p_c, cavity, volume, cavitation_pressure, bulk_modulus):
    """e = p_c - p_v - beta V_cav / V [Pa] of the stored pair (p_c, V_cav) (`oil_column`)."""
    return p_c - cavitation_pressure - bulk_modulus * cavity / volume


@njit(cache=True)
def oil_column(p_c, cavity, volume, cavitation_pressure, bulk_modulus):
    """(cylinder pressure p_c [Pa], cavity volume V_cav [m^3]) of the stored pair (p_c, V_cav) in a
    cylinder of volume V = V0 + A_c s_c [m^3]; the cavity is open when the returned V_cav > 0.

    A state on the model's two branches has p_c >= p_v with V_cav = 0 (closed column) or
    p_c = p_v with V_cav > 0 (open). Between the stages of a step the pair also takes other
    values; it is read through the excess pressure e = p_c - p_v - beta V_cav / V, which moves
    continuously through the switch (e' = beta (u + q_a - A_c s_c') / V on both branches):
    e >= 0 is a closed column at p_v + e, e < 0 a cavity of volume -e V / beta. So the right-hand
    side is continuous; it has a kink at e = 0, which the plant's integrator steps to (`plant.advance`).
    """
    excess = excess_pressure(p_c, cavity, volume, cavitation_pressure, bulk_modulus)
    if excess >= 0.0:
        return cavitation_pressure + excess, 0.0
    return cavitation_pressure, -excess * volume / bulk_modulus


@njit(cache=True)
def cavity_inflow(flow_in, cavity, volume):
    """Oil flow into a cavitating cylinder [m^3/s] for the flow its ports would pass, flow_in =
    u + q_a: none out of it once the cavity fills its volume V [m^3] (the cylinder is empty)."""
    if flow_in < 0.0 and cavity >= volume:
        return 0.0
    return flow_in


@njit(cache=True)
def gas_volume(p_a, volume, precharge, adiabatic_index):
    """Adiabatic gas volume of the accumulator V_g = V_T (p_pr / p_a)^(1/k) [m^3] (eq. 10)."""
    return volume * (precharge / p_a) ** (1.0 / adiabatic_index)


@njit(cache=True)
def accumulator_pressure_rate(p_a, q_a, volume, precharge, adiabatic_index):
    """dp_a/dt [Pa/s]: the gas is compressed when oil leaves towards the cylinder (eq. 10)."""
    return -adiabatic_index * p_a * q_a / gas_volume(p_a, volume, precharge, adiabatic_index)
