"""Body attitude as an attitude sensor reports it: a quaternion (REP 103), from which the body
law recovers roll and pitch.

The round trip angles -> quaternion -> angles is not exact in floating point (it moves the last
bits), and the valve's dead zone can amplify a last-bit difference into a different command. So
the batch simulator passes its measurements through the same round trip as the ROS messages do,
with the very same functions, and the two stay equal to the bit.
"""

import math

import numpy as np


def quaternion_from_roll_pitch(roll, pitch):
    """(x, y, z, w) of roll about x then pitch about y (REP 103 angles, yaw 0)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    return sr * cp, cr * sp, -sr * sp, cr * cp


def roll_pitch_from_quaternion(x, y, z, w):
    """(roll, pitch) [rad] of a quaternion without yaw (REP 103 angles)."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    return roll, math.asin(s)


def as_reported(roll, pitch):
    """Roll and pitch (B,) in core signs (pitch front up) after the sensor's quaternion:
    REP 103 pitch is nose down, hence the two negations."""
    out = [roll_pitch_from_quaternion(*quaternion_from_roll_pitch(r, -p)) for r, p in zip(roll, pitch)]
    return np.array([r for r, _ in out]), np.array([-p for _, p in out])
