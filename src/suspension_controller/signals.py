"""What the controllers receive: body and strut measurements (core signs, SI units).

Core signs (docs/model.md, Frames): heave z_s up, roll theta left side up, pitch phi front up (the
paper's sign; the message layer negates pitch for REP 103). Corner order 0 fr, 1 fl, 2 rl, 3 rr
(Table 1 corners 1..4, `suspension_plant.corners`).

`from_outputs` builds a measurement from the plant's output array without copying where numpy
allows (views). The plant overwrites its output array in place at every step, so such a
measurement follows the plant: `copy()` it to keep a snapshot.
"""

import functools
from dataclasses import dataclass, fields

import numpy as np

from suspension_plant import model as m
from suspension_plant.corners import N_CORNERS

from .attitude import as_reported

ALL_CORNERS = tuple(range(N_CORNERS))


@dataclass
class BodyMeasurement:
    """Body pose, rates and accelerations, each (B,): the body node's input (IMU and pose).

    heave z_s [m], roll theta [rad], pitch phi [rad]; their rates [m/s, rad/s] (inertial,
    Euler-angle rates) and accelerations [m/s^2, rad/s^2] (an IMU measures these). Optionally
    the four strokes s_c [m] and stroke rates [m/s] (B, 4), for a body law that reads them
    (`uses_strokes`); the batch simulator gives them, the graph's body node does not.
    """

    heave: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    heave_rate: np.ndarray
    roll_rate: np.ndarray
    pitch_rate: np.ndarray
    heave_acc: np.ndarray
    roll_acc: np.ndarray
    pitch_acc: np.ndarray
    stroke: np.ndarray | None = None
    stroke_rate: np.ndarray | None = None

    @property
    def batch(self):
        """Number of scenarios B."""
        return self.heave.shape[0]

    @classmethod
    def from_outputs(cls, y):
        """From the plant outputs y (B, N_OUT) (`suspension_plant.model.Y_*`): views, but for roll
        and pitch, which come through the attitude sensor's quaternion as in the ROS graph; with the
        four strokes and stroke rates (B, 4), for a body law that reads them."""
        y = np.atleast_2d(y)
        roll, pitch = as_reported(y[:, m.Y_ROLL], y[:, m.Y_PITCH])
        return cls(y[:, m.Y_HEAVE], roll, pitch,
                   y[:, m.Y_HEAVE_RATE], y[:, m.Y_ROLL_RATE], y[:, m.Y_PITCH_RATE],
                   y[:, m.Y_HEAVE_ACC], y[:, m.Y_ROLL_ACC], y[:, m.Y_PITCH_ACC],
                   y[:, m.Y_STROKE:m.Y_STROKE + N_CORNERS], y[:, m.Y_STROKE_RATE:m.Y_STROKE_RATE + N_CORNERS])

    @classmethod
    def from_vectors(cls, pose, rates=None, accelerations=None, stroke=None):
        """From (B, 3) arrays ordered (heave, roll, pitch); rates and accelerations default to 0;
        strokes (B, 4) if given, at zero stroke rate."""
        pose = np.atleast_2d(np.asarray(pose, dtype=float))
        rates = np.zeros_like(pose) if rates is None else np.atleast_2d(np.asarray(rates, dtype=float))
        acc = np.zeros_like(pose) if accelerations is None else np.atleast_2d(np.asarray(accelerations, dtype=float))
        strokes = (None, None)
        if stroke is not None:
            stroke = np.atleast_2d(np.asarray(stroke, dtype=float))
            strokes = (stroke, np.zeros_like(stroke))
        return cls(*(a[:, k] for a in (pose, rates, acc) for k in range(3)), *strokes)

    def copy(self):
        """A snapshot that no longer follows the plant's output array."""
        return type(self)(*(None if getattr(self, f.name) is None else np.array(getattr(self, f.name), dtype=float)
                            for f in fields(self)))


@functools.lru_cache(maxsize=64)
def _checked_corners(corners):
    """(corners as ints, whether they are consecutive and ascending), or ValueError unless they are
    distinct corner indices; once per tuple, since the batch simulator asks it every tick."""
    corners = tuple(int(c) for c in corners)
    if any(c < 0 or c >= N_CORNERS for c in corners) or len(set(corners)) != len(corners):
        raise ValueError(f"corners {corners} must be distinct indices in 0..{N_CORNERS - 1}")
    return corners, all(b == a + 1 for a, b in zip(corners, corners[1:]))


@dataclass
class StrutMeasurement:
    """What one strut node measures at its C corners, each (B, C).

    stroke s_c [m] (positive extending), stroke_rate s_c' [m/s], cylinder_pressure p_c [Pa],
    accumulator_pressure p_a [Pa], strut_force F_s [N] (load cell: the real force on the body,
    hysteresis and bump stop included); corners : the corner indices of the C columns.
    """

    stroke: np.ndarray
    stroke_rate: np.ndarray
    cylinder_pressure: np.ndarray
    accumulator_pressure: np.ndarray
    strut_force: np.ndarray
    corners: tuple = ALL_CORNERS

    @property
    def batch(self):
        """Number of scenarios B."""
        return self.stroke.shape[0]

    @classmethod
    def from_outputs(cls, y, corners=ALL_CORNERS):
        """From the plant outputs y (B, N_OUT) for the given corners (views if they are
        consecutive and ascending, e.g. all four or a single one; copies otherwise)."""
        y = np.atleast_2d(y)
        corners, consecutive = _checked_corners(tuple(corners))

        def block(start):
            if consecutive:
                return y[:, start + corners[0]:start + corners[-1] + 1]
            return y[:, [start + c for c in corners]]

        return cls(block(m.Y_STROKE), block(m.Y_STROKE_RATE), block(m.Y_CYL_P), block(m.Y_ACC_P),
                   block(m.Y_STRUT_FORCE), corners)

    def subset(self, corners):
        """The measurement of some of these corners (given by corner index), as views where possible."""
        cols = [self.corners.index(c) for c in corners]
        consecutive = all(b == a + 1 for a, b in zip(cols, cols[1:]))
        pick = (lambda a: a[:, cols[0]:cols[-1] + 1]) if consecutive else (lambda a: a[:, cols])
        return type(self)(pick(self.stroke), pick(self.stroke_rate), pick(self.cylinder_pressure),
                          pick(self.accumulator_pressure), pick(self.strut_force), tuple(corners))

    def copy(self):
        """A snapshot that no longer follows the plant's output array."""
        return type(self)(*(np.array(getattr(self, f.name), dtype=float) for f in fields(self)[:-1]),
                          self.corners)
