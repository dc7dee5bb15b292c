"""Body attitude as an attitude sensor reports it: a quaternion (REP 103), from which the body
law recovers roll and pitch.

The round trip angles -> quaternion -> angles is not exact in floating point (it moves the last
bits), and the valve's dead zone can amplify a last-bit difference into a different command. So
the batch simulator passes its measurements through the same round trip as the ROS messages do,
with the very same compiled functions, and the two stay equal to the bit. Compiled because the
batch simulator makes the round trip for every scenario at every tick.
"""

import math

import numpy as np

from suspension_plant.jit import njit


@njit(cache=True)
def quaternion_from_roll_pitch(roll, pitch):
    """(x, y, z, w) of roll about x then pitch about y (REP 103 angles, yaw 0)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    return sr * cp, cr * sp, -sr * sp, cr * cp


@njit(cache=True)
def roll_pitch_from_quaternion(x, y, z, w):
    """(roll, pitch) [rad] of a quaternion without yaw (REP 103 angles)."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    return roll, math.asin(s)


@njit(cache=True)
def _round_trip(roll, pitch, roll_out, pitch_out):
    for b in range(roll.shape[0]):
        r, p = roll_pitch_from_quaternion(*quaternion_from_roll_pitch(roll[b], -pitch[b]))
        roll_out[b] = r
        pitch_out[b] = -p


def as_reported(roll, pitch):
    """Roll and pitch (B,) in core signs (pitch front up) after the sensor's quaternion:
    REP 103 pitch is nose down, hence the two negations."""
    roll = np.asarray(roll, dtype=float)
    roll_out, pitch_out = np.empty(roll.shape[0]), np.empty(roll.shape[0])
    _round_trip(roll, np.asarray(pitch, dtype=float), roll_out, pitch_out)
    return roll_out, pitch_out
