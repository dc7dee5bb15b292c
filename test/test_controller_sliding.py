"""Lower level: the controller's strut model and the sliding strut law (docs/model.md "Lower level")."""

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_controller_support import PERIOD, ideal_actuator, static_plant

from support import preset, preset_config
from suspension_controller.actuator_model import IdealStrutModel, dz_from_stroke
from suspension_controller.signals import StrutMeasurement
from suspension_controller.sliding import SlidingStrutLaw
from suspension_plant import equilibrium, parameters
from suspension_plant import model as m
from suspension_plant.geometry import cylinder_kinematics, design_length
from suspension_plant.hydraulics import accumulator_pressure_rate, cylinder_pressure_rate, orifice_flow


def moving_state(shared, seed=0):
    """A plant state off equilibrium (body and wheels moving, pressures apart), its params and
    static forces."""
    p = parameters.pack(shared)
    x, f0 = equilibrium.static_state(p)
    rng = np.random.default_rng(seed)
    x[m.HEAVE:m.HEAVE + 3] += [0.004, 0.01, -0.008]
    x[m.HEAVE_RATE:m.HEAVE_RATE + 3] = [0.1, 0.05, -0.03]
    x[m.WHEEL_V:m.WHEEL_V + 4] = rng.normal(0.0, 0.1, 4)
    x[m.ACC_P:m.ACC_P + 4] *= 1.0 + rng.normal(0.0, 0.05, 4)
    return x, p, f0


def test_inverse_geometry():
    for dz in np.linspace(-0.06, 0.06, 13):
        l3, _, _ = cylinder_kinematics(dz, 0.2, 0.25)
        assert abs(dz_from_stroke(l3 - design_length(0.2, 0.25), 0.2, 0.25) - dz) < 1e-12


@pytest.mark.parametrize("transmission", ["paper", "virtual_work"])
def test_model_ideal_force_equals_plant(transmission):
    shared = preset("realistic", strut__transmission=transmission)
    x, p, f0 = moving_state(shared)
    y = m.outputs(x, np.zeros(4), np.zeros(4), np.zeros(4), p, f0)
    terms = IdealStrutModel(shared).terms(StrutMeasurement.from_outputs(y[None]))
    np.testing.assert_allclose(terms["ideal_force"][0], y[m.Y_IDEAL_FORCE:m.Y_IDEAL_FORCE + 4], rtol=1e-12)


@pytest.mark.parametrize("transmission", ["paper", "virtual_work"])
@pytest.mark.parametrize("name", ["paper", "realistic"])
def test_continuous_inversion_gives_the_wanted_force_rate(name, transmission):
    """dF^_s/dt of the plant under the computed flow equals the wanted rate, up to the neglected
    eta s_c'' G term (computed here from the plant and added back)."""
    shared = preset(name, strut__transmission=transmission)
    x, p, f0 = moving_state(shared, seed=1)
    zero = np.zeros(4)
    strut = StrutMeasurement.from_outputs(m.outputs(x, zero, zero, zero, p, f0)[None])
    model = IdealStrutModel(shared)
    wanted = np.array([[1000.0, -2000.0, 500.0, 0.0]])
    u = model.flow_for_force_rate(strut, model.terms(strut), wanted)[0]
    dx = m.rhs(x, u, zero, zero, p, f0)
    eps = 1e-7
    y_plus = m.outputs(x + eps * dx, u, zero, zero, p, f0)
    y_minus = m.outputs(x - eps * dx, u, zero, zero, p, f0)
    d = lambda k: (y_plus[k:k + 4] - y_minus[k:k + 4]) / (2 * eps)
    ratio = model.terms(strut)["ratio"][0]
    neglected = -shared["strut.viscous_friction"] * d(m.Y_STROKE_RATE) * ratio
    np.testing.assert_allclose(d(m.Y_IDEAL_FORCE) - neglected, wanted[0], atol=0.05)
    assert np.abs(neglected).max() < 1.0          # what neglecting s_c'' costs here [N/s]


def test_held_command_reaches_the_wanted_pressure_change():
    """held_command = exact: with the orifice and accumulator of the realistic preset (time
    constant below a period) the held flow changes p_c by p_c' h over the period, checked by
    integrating the plant's own hydraulic equations; the continuous law falls far short."""
    shared = preset("realistic")
    p = parameters.pack(shared)
    area, v0, beta = shared["strut.piston_area"], shared["strut.dead_volume"], shared["strut.bulk_modulus"]
    orifice = [shared[k] for k in ("orifice.discharge_coefficient", "orifice.area", "orifice.oil_density",
                                   "orifice.transition_pressure")]
    corner, h = 2, PERIOD
    precharge = shared["accumulator.precharge"][corner]
    stroke, rate = 0.01, 0.02
    p_c, p_a = 3.4e6, 3.3e6
    strut = StrutMeasurement(np.array([[stroke]]), np.array([[rate]]), np.array([[p_c]]), np.array([[p_a]]),
                             np.array([[0.0]]), (corner,))
    model = IdealStrutModel(shared, (corner,))
    terms = model.terms(strut)
    wanted_pressure_rate = 2e7                    # [Pa/s]: 20 kPa over the period
    force_rate = terms["ratio"] * area * wanted_pressure_rate + terms["ideal_force"] / terms["ratio"] \
        * terms["ratio_slope"] * rate

    def pressure_change(u):
        def f(t, s):
            q = orifice_flow(s[1] - s[0], *orifice)
            return [cylinder_pressure_rate(u + q, rate, stroke + rate * t, area, v0, beta),
                    accumulator_pressure_rate(s[1], q, shared["accumulator.volume"], precharge,
                                              shared["accumulator.adiabatic_index"])]
        sol = solve_ivp(f, (0.0, h), [p_c, p_a], method="Radau", rtol=1e-10, atol=1e-3)
        return sol.y[0, -1] - p_c

    exact = pressure_change(model.flow_for_force_rate(strut, terms, force_rate, hold=h)[0, 0])
    continuous = pressure_change(model.flow_for_force_rate(strut, terms, force_rate)[0, 0])
    target = wanted_pressure_rate * h
    assert abs(exact - target) < 0.03 * target     # linearisation of the orifice over the period
    assert abs(continuous - target) > 0.3 * target
    assert p[parameters.ORIFICE_AREA] > 1e-7       # (the realistic preset's orifice is the fast one)


def test_barrier_and_rest_force():
    shared = preset()
    law = SlidingStrutLaw(shared, {"barrier_gain": 90.0}, PERIOD)
    smax = shared["strut.stroke_max"]
    stroke = np.array([[-0.03, 0.0, 0.01, 0.035]])
    requested = np.array([[5000.0, 4000.0, 3000.0, 4000.0]])
    np.testing.assert_allclose(law.rest_force(requested, stroke),
                               requested - 90.0 * np.tan(math.pi * stroke / (2 * smax)), rtol=1e-12)
    # beyond barrier_clip * s_c,max the barrier goes on as its tangent line: continuous, monotone
    s = np.linspace(-1.2 * smax, 1.2 * smax, 2001)
    b, slope = law.barrier(s)
    assert np.all(np.diff(b) > 0)
    delta = 1e-8
    numeric = (law.barrier(s + delta)[0] - law.barrier(s - delta)[0]) / (2 * delta)
    np.testing.assert_allclose(numeric, slope, rtol=1e-5)


def run_step(shared, settings, period, duration, step=(300.0, -200.0, 500.0, -400.0)):
    """The sliding law drives all four struts of the real plant towards F_r = static + step
    (constant, F_r' = 0). Returns times (n,) and psi(t) / psi(0) (n, 4), psi from the PLANT's
    ideal force (not the controller's)."""
    plant = static_plant(shared, period=period)
    law = SlidingStrutLaw(shared, settings, period)
    requested = plant.static_force + np.asarray(step)
    y = plant.outputs
    psi0 = y[:, m.Y_IDEAL_FORCE:m.Y_IDEAL_FORCE + 4] - requested
    law.reset(StrutMeasurement.from_outputs(y), requested, 0 * requested)
    ratios = []
    for _ in range(int(round(duration / period))):
        u = law.step(StrutMeasurement.from_outputs(y), requested, np.zeros_like(requested))
        y = plant.step(u, np.zeros((1, 4)))
        ratios.append((y[0, m.Y_IDEAL_FORCE:m.Y_IDEAL_FORCE + 4] - requested[0]) / psi0[0])
    return period * np.arange(1, len(ratios) + 1), np.array(ratios)


@pytest.mark.parametrize("period, tolerance", [(1e-3, 0.06), (1e-4, 0.005)])
def test_force_step_converges_with_time_constant(period, tolerance):
    """Ideal actuator (mu1 = 1, mu2 = 0, no dead zone), a = 0: psi(t)/psi(0) follows exp(-t/T_L).

    Tolerance on |psi/psi0 - exp(-t/T_L)| over 8 T_L: the held command realises forward Euler,
    (1 - h/T_L)^k, at most h / (2 e T_L) = 0.018 below the exponential at h = 1 ms, T_L = 10 ms;
    the rest is the wheels moving on the stiff oil column within a period (the half-period
    stroke-rate extrapolation removes most of it; measured 0.048 at 1 ms, 0.0015 at 0.1 ms) and
    the neglected s_c'' (eta s_c'' G below 1 N here, under 0.5 % of the steps).
    """
    time_constant = 0.01
    t, ratio = run_step(ideal_actuator(), {"barrier_gain": 0.0, "time_constant": time_constant}, period,
                        8 * time_constant)
    error = np.abs(ratio - np.exp(-t / time_constant)[:, None])
    assert error.max() < tolerance
    # one period after the step the prediction is nearly exact
    assert np.abs(ratio[0] - math.exp(-period / time_constant)).max() < 0.01


def test_force_step_on_the_realistic_preset():
    """Same on the realistic preset (fast orifice, soft accumulator): the exact held command
    keeps the convergence at T_L (measured error 0.075, from the accumulator and wheel motion
    within periods); the continuous law at the sample converges several times slower."""
    shared = ideal_actuator("realistic")
    time_constant = 0.01
    base = {"barrier_gain": 0.0, "time_constant": time_constant}
    t, ratio = run_step(shared, base, 1e-3, 8 * time_constant)
    assert np.abs(ratio - np.exp(-t / time_constant)[:, None]).max() < 0.1
    _, slow = run_step(shared, dict(base, held_command="continuous"), 1e-3, 8 * time_constant)
    k = int(round(time_constant / 1e-3)) - 1
    assert slow[k].min() > 0.6                     # at t = T_L still above 0.6, against exp(-1) = 0.37


def test_boundary_layer_term():
    """T_L psi' + psi = -T_L K sat(psi/Phi): outside the layer an extra constant rate K, inside
    it a faster linear convergence 1/T_L + K/Phi; closed loop against that ODE sampled at h."""
    shared = ideal_actuator()
    settings = {"barrier_gain": 0.0, "time_constant": 0.02, "switching_gain": 3e4, "boundary_layer": 100.0}
    law = SlidingStrutLaw(shared, settings, PERIOD)
    psi = np.array([-500.0, -50.0, 0.0, 50.0, 500.0])
    np.testing.assert_allclose(law.force_rate_law(psi),
                               -psi / 0.02 - 3e4 * np.clip(psi / 100.0, -1, 1), rtol=1e-12)
    t, ratio = run_step(shared, settings, PERIOD, 0.08, step=(400.0, -400.0, 400.0, -400.0))
    reference = [1.0]
    for _ in t:                                    # the same law on psi alone, held over each period
        value = reference[-1] * 400.0
        reference.append((value + PERIOD * float(law.force_rate_law(np.array(value)))) / 400.0)
    # measured 0.086: the faster loop (1/T_L + K/Phi = 350 1/s inside the layer) feels the
    # wheels' motion within a period more than the plain one (0.053 at T_L = 0.02 s)
    assert np.abs(ratio - np.array(reference[1:])[:, None]).max() < 0.1
    plain = run_step(shared, dict(settings, switching_gain=0.0), PERIOD, 0.08, step=(400.0, -400.0, 400.0, -400.0))
    k = int(round(0.02 / PERIOD)) - 1              # at t = T_L: switching term well below the plain law
    assert np.abs(ratio[k]).max() < 0.5 * np.abs(plain[1][k]).min()


def test_setting_checks():
    shared = preset()
    with pytest.raises(ValueError, match="below the control period"):
        SlidingStrutLaw(shared, {"time_constant": 5e-4}, PERIOD)
    with pytest.raises(ValueError, match="barrier_gain': must be >= 0, got -1.0"):
        SlidingStrutLaw(shared, {"barrier_gain": -1.0}, PERIOD)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        SlidingStrutLaw(shared, {"switching_gain": 1e5, "boundary_layer": 100.0}, PERIOD)  # 1e-3 (100 + 1000)
    assert any("boundary layer" in str(w.message) and "1.10 > 1" in str(w.message) for w in caught)


@pytest.mark.parametrize("time_constant, gain, layer, per_tick", [
    (0.01, 2e5, 100.0, 2.1),      # the recipe validation.md once documented: 1e-3 (100 + 2000)
    (0.01, 1e6, 10.0, 100.1),
    (1e-3, 1e5, 99.0, 2.0101),    # T_L = h: no layer makes it monotone, none is suggested
])
def test_a_switching_term_the_sampled_loop_cannot_follow_is_refused(time_constant, gain, layer, per_tick):
    """h (1/T_L + K/Phi) > 2: psi_k+1 = (1 - h (1/T_L + K/Phi)) psi_k grows inside the layer."""
    settings = {"time_constant": time_constant, "switching_gain": gain, "boundary_layer": layer}
    with pytest.raises(ValueError, match=f"= {per_tick:.3g} > 2") as info:
        SlidingStrutLaw(preset(), settings, PERIOD)
    message = str(info.value)
    assert "switching_gain" in message and "boundary_layer" in message
    if time_constant > PERIOD:  # the suggested layer is the one with h (1/T_L + K/Phi) = 1
        suggested = float(message.rsplit("boundary_layer >= ", 1)[1].split()[0])
        assert PERIOD * (1.0 / time_constant + gain / suggested) == pytest.approx(1.0, rel=1e-3)
    else:
        assert "monotone" not in message


def test_switching_term_just_inside_the_limit_is_built():
    """h (1/T_L + K/Phi) = 1.99 warns and builds; 0.9 (K = 2e5, Phi = 250 N) builds silently."""
    with pytest.warns(UserWarning, match="1.99 > 1"):
        SlidingStrutLaw(preset(), {"switching_gain": 1.89e5, "boundary_layer": 100.0}, PERIOD)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        SlidingStrutLaw(preset(), {"switching_gain": 2e5, "boundary_layer": 250.0}, PERIOD)


def test_the_refusal_names_both_keys_of_the_configuration():
    from suspension_controller.closed_loop import SettingRefused, check_controllers

    config = preset_config("paper", ["strut_controller.switching_gain=2e5", "strut_controller.boundary_layer=100"])
    for name in ("sliding", "adaptive"):  # the adaptive law inherits the check
        with pytest.raises(SettingRefused) as info:
            check_controllers(config, [name])
        assert str(info.value).startswith("strut_controller.switching_gain, strut_controller.boundary_layer: "
                                          f"refused by controller {name!r}")
