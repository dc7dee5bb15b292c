"""The adaptive strut law [reconstructed]: estimator and closed loop."""

import numpy as np
from test_controller_support import PERIOD, ideal_actuator, preset, static_plant

from suspension_controller import controller_model
from suspension_controller.actuator_model import IdealStrutModel
from suspension_controller.adaptive import AdaptiveStrutLaw
from suspension_controller.signals import StrutMeasurement
from suspension_controller.sliding import SlidingStrutLaw
from suspension_plant import model as m


def synthetic(shared, pressure, gain, offset):
    """Strut measurements (B=1, C=1, corner 0) at rest with the given cylinder pressure and a
    load cell reading gain * F^_s + offset (the truth the estimator must find)."""
    zero = np.zeros((1, 1))
    strut = StrutMeasurement(zero, zero, np.full((1, 1), pressure), np.full((1, 1), pressure), zero, (0,))
    ideal = IdealStrutModel(shared, (0,)).terms(strut)["ideal_force"]
    strut.strut_force = gain * ideal + offset
    return strut


def run_estimator(settings, gain, offset, seconds=20.0):
    shared = preset()
    law = AdaptiveStrutLaw(shared, settings, PERIOD, (0,))
    requested = np.full((1, 1), 4000.0)
    for k in range(int(seconds / PERIOD)):
        pressure = 4e6 * (1.0 + 0.5 * np.sin(2 * np.pi * 2.0 * k * PERIOD))     # persistent excitation
        law.step(synthetic(shared, pressure, gain, offset), requested, np.zeros((1, 1)))
    return float(law.gain[0, 0]), float(law.offset[0, 0])


def test_estimator_finds_gain_and_offset():
    """With excitation and no leakage the estimates converge to the true gain and offset."""
    gain, offset = run_estimator({"adaptive.leakage": 0.0, "adaptive.gain_time": 0.1}, 0.8, 700.0)
    assert abs(gain - 0.8) < 1e-3
    assert abs(offset - 700.0) < 5.0


def test_leakage_bias_is_small():
    """sigma-modification biases the estimates towards (1, 0); with the default sigma the bias
    of the force estimate stays within a few per cent of the offset."""
    shared = preset()
    gain, offset = run_estimator({}, 0.8, 700.0)
    strut = synthetic(shared, 4e6, 0.8, 700.0)
    ideal = IdealStrutModel(shared, (0,)).terms(strut)["ideal_force"][0, 0]
    assert abs(gain * ideal + offset - strut.strut_force[0, 0]) < 0.05 * 700.0


def test_projection_keeps_gain_positive():
    gain, _ = run_estimator({"adaptive.leakage": 0.0, "adaptive.gain_time": 0.1}, -1.0, 0.0, seconds=5.0)
    assert gain == AdaptiveStrutLaw.SETTINGS[[s.key for s in AdaptiveStrutLaw.SETTINGS].index("adaptive.gain_min")].default


def test_reset_matches_the_load_cell():
    shared = preset()
    law = AdaptiveStrutLaw(shared, {}, PERIOD, (0,))
    strut = synthetic(shared, 4.5e6, 0.7, -300.0)
    law.reset(strut)
    ideal = IdealStrutModel(shared, (0,)).terms(strut)["ideal_force"]
    np.testing.assert_allclose(law.gain * ideal + law.offset, strut.strut_force, rtol=1e-12)


def settle(law_class, shared, model, seconds=0.5, step=(300.0, -200.0, 500.0, -400.0)):
    """Drive the plant's four struts towards F_r = static + step; the real (load cell) force after
    `seconds`."""
    plant = static_plant(shared)
    law = law_class(model, {"barrier_gain": 0.0}, PERIOD)
    requested = plant.static_force + np.asarray(step)
    y = plant.outputs
    for _ in range(int(seconds / PERIOD)):
        y = plant.step(law.step(StrutMeasurement.from_outputs(y), requested, np.zeros_like(requested)),
                       np.zeros((1, 4)))
    return y[0, m.Y_STRUT_FORCE:m.Y_STRUT_FORCE + 4], requested[0]


def test_adaptation_removes_a_model_gain_error():
    """The controller's model over-estimates the piston area by 25 %: the sliding law then
    delivers F_r / 1.25 (it trusts its F^_s), the adaptive law corrects from the load cell."""
    shared = ideal_actuator()
    model = controller_model(shared, {"model.strut.piston_area": 1.25 * shared["strut.piston_area"]})
    sliding, requested = settle(SlidingStrutLaw, shared, model)
    adaptive, _ = settle(AdaptiveStrutLaw, shared, model)
    np.testing.assert_allclose(sliding, requested / 1.25, rtol=0.01)
    np.testing.assert_allclose(adaptive, requested, rtol=0.01)
