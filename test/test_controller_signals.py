"""Measurement containers built from plant outputs."""

import re

import numpy as np
import pytest

from suspension_controller.attitude import as_reported, quaternion_from_roll_pitch, roll_pitch_from_quaternion
from suspension_controller.signals import BodyMeasurement, StrutMeasurement
from suspension_plant import model as m


def outputs(batch=3):
    return np.random.default_rng(0).normal(size=(batch, m.N_OUT))


def test_body_from_outputs_is_a_view():
    y = outputs()
    body = BodyMeasurement.from_outputs(y)
    names = ("heave", "heave_rate", "roll_rate", "pitch_rate", "heave_acc", "roll_acc", "pitch_acc")
    columns = (m.Y_HEAVE, m.Y_HEAVE_RATE, m.Y_ROLL_RATE, m.Y_PITCH_RATE, m.Y_HEAVE_ACC, m.Y_ROLL_ACC, m.Y_PITCH_ACC)
    for name, col in zip(names, columns):
        np.testing.assert_array_equal(getattr(body, name), y[:, col])
        assert np.shares_memory(getattr(body, name), y)
    # attitude comes through the sensor's quaternion: equal to the last bits only
    np.testing.assert_allclose(body.roll, y[:, m.Y_ROLL], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(body.pitch, y[:, m.Y_PITCH], rtol=1e-14, atol=1e-16)
    snapshot = body.copy()
    y[:, m.Y_HEAVE] += 1.0
    np.testing.assert_array_equal(body.heave, y[:, m.Y_HEAVE])            # follows the plant
    assert not np.shares_memory(snapshot.heave, y)
    np.testing.assert_allclose(snapshot.heave, y[:, m.Y_HEAVE] - 1.0, rtol=1e-12)  # the copy does not follow
    assert body.batch == 3


def test_attitude_round_trip_is_the_interpreted_one_bit_for_bit():
    # compiled for the batch loop; the interpreted source (Python's math, what the graph ran
    # before) is the reference, so bags and baselines keep their last bits
    rng = np.random.default_rng(7)
    for scale in (1e-9, 1e-3, 0.1, 1.5):
        roll, pitch = rng.uniform(-scale, scale, (2, 2000))
        quaternions = [quaternion_from_roll_pitch.py_func(r, -p) for r, p in zip(roll, pitch)]
        angles = np.array([roll_pitch_from_quaternion.py_func(*q) for q in quaternions])
        got_roll, got_pitch = as_reported(roll, pitch)
        assert np.array_equal(got_roll, angles[:, 0]) and np.array_equal(got_pitch, -angles[:, 1])
        assert [quaternion_from_roll_pitch(r, -p) for r, p in zip(roll, pitch)] == quaternions


def test_strut_from_outputs():
    y = outputs()
    starts = {"stroke": m.Y_STROKE, "stroke_rate": m.Y_STROKE_RATE, "cylinder_pressure": m.Y_CYL_P,
              "accumulator_pressure": m.Y_ACC_P, "strut_force": m.Y_STRUT_FORCE}
    for corners, view in (((0, 1, 2, 3), True), ((2,), True), ((1, 2), True), ((3, 0), False)):
        strut = StrutMeasurement.from_outputs(y, corners)
        assert strut.corners == corners
        for name, start in starts.items():
            value = getattr(strut, name)
            assert value.shape == (3, len(corners))
            np.testing.assert_array_equal(value, y[:, [start + c for c in corners]])
            assert np.shares_memory(value, y) == view
    four = StrutMeasurement.from_outputs(y)
    sub = four.subset((1, 3))
    np.testing.assert_array_equal(sub.stroke, StrutMeasurement.from_outputs(y, (1, 3)).stroke)
    assert sub.corners == (1, 3)


def test_strut_corners_are_checked_on_every_call_and_lists_are_taken():
    y = outputs()
    for bad in ((0, 0), (1, 4), (-1,)):
        for _ in range(2):  # the check is memoised: a refusal must not be
            with pytest.raises(ValueError, match=re.escape(f"corners {bad} must be distinct")):
                StrutMeasurement.from_outputs(y, bad)
    listed = StrutMeasurement.from_outputs(y, [3, 1])
    assert listed.corners == (3, 1)
    np.testing.assert_array_equal(listed.stroke, y[:, [m.Y_STROKE + 3, m.Y_STROKE + 1]])
