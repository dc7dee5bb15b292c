"""Upper level: the synergetic body law (MODEL.md eq. 19 to 22, z up) and the allocation of the
modal demands to four requested strut forces (eq. 2, 16, 23).

    u_z     = M (g + lambda2 (z_ref - z_s) - lambda1 z_s')
    u_phi   = I_y (lambda4 (phi_ref - phi) - lambda3 phi') / cos(phi)        pitch
    u_theta = I_x (lambda6 (theta_ref - theta) - lambda5 theta') / cos(theta)  roll

    [1 1 1 1; y1 y2 y3 y4; x1 x2 x3 x4; 0 0 y3 y4] F_r = [u_z, u_theta, u_phi, 0]

The rate F_r' that the strut laws need is by default computed analytically from the measured
body accelerations (an IMU measures them; the plant outputs them): the derivative of the
expressions above with z_s'', theta'', phi'' taken from the measurement. Option
``rate_source: difference`` instead differences F_r over one control period and smooths it with
a first-order low-pass of time constant ``rate_filter_time`` (for a body node without an IMU).
"""

import numpy as np

from suspension_plant.equilibrium import allocation_matrix

from .settings import Setting, resolve
from .signals import ALL_CORNERS, BodyMeasurement

RATE_SETTINGS = (
    Setting("rate_source", "imu", "-", "where F_r' comes from: analytic from the measured body accelerations "
            "(imu) or a low-pass filtered difference of F_r (difference)", choices=("imu", "difference")),
    Setting("rate_filter_time", 0.005, "s", "time constant of the low-pass on the differenced F_r "
            "(rate_source = difference only); 0 = raw difference", low=0.0, high=1.0),
)


class Allocation:
    """Modal demands (u_z [N], u_theta [N m], u_phi [N m]) -> four strut forces [N] (eq. 2, 23).

    The 4x4 matrix is `suspension_plant.equilibrium.allocation_matrix` on the model's corner
    positions; its inverse is formed once (it is constant and well conditioned).
    """

    def __init__(self, model):
        self.matrix = allocation_matrix(model["vehicle.corner_x"], model["vehicle.corner_y"])
        self.inverse = np.linalg.inv(self.matrix)

    def forces(self, u_z, u_theta, u_phi):
        """(B, 4) strut forces for modal demands, each (B,) (or scalars)."""
        u_z, u_theta, u_phi = np.broadcast_arrays(np.asarray(u_z, float), np.asarray(u_theta, float),
                                                  np.asarray(u_phi, float))
        inv = self.inverse
        return (np.multiply.outer(u_z, inv[:, 0]) + np.multiply.outer(u_theta, inv[:, 1])
                + np.multiply.outer(u_phi, inv[:, 2]))


class BodyLawBase:
    """Common part of body laws: settings, allocation, the F_r' source, reset and rest.

    A subclass defines `SETTINGS` (its own + RATE_SETTINGS) and `modal_demand(body)`.
    """

    SETTINGS = RATE_SETTINGS

    def __init__(self, model, settings, period, corners=ALL_CORNERS):
        if tuple(corners) != ALL_CORNERS:
            raise ValueError(f"a body law serves all four corners {ALL_CORNERS}, not {tuple(corners)}")
        self.settings = resolve(type(self).SETTINGS, settings)
        self.period = float(period)
        self.corners = ALL_CORNERS
        self.mass = float(model["vehicle.body_mass"])
        self.roll_inertia = float(model["vehicle.roll_inertia"])
        self.pitch_inertia = float(model["vehicle.pitch_inertia"])
        self.gravity = float(model["vehicle.gravity"])
        self.allocation = Allocation(model)
        self._previous = None
        self._rate = None

    def modal_demand(self, body):
        """((u_z, u_theta, u_phi), (u_z', u_theta', u_phi')), each (B,), the second from the
        measured accelerations."""
        raise NotImplementedError

    def _forces(self, body):
        (u, du) = self.modal_demand(body)
        return self.allocation.forces(*u), self.allocation.forces(*du)

    def reset(self, body):
        """Initialise the F_r' filter from the current measurement (bumpless take-over)."""
        force, rate = self._forces(body)
        self._previous = force
        self._rate = np.where(np.isfinite(rate), rate, 0.0)

    def step(self, body):
        """One control tick: (requested_force F_r (B, 4) [N], requested_force_rate F_r' (B, 4) [N/s])."""
        force, rate = self._forces(body)
        if self.settings["rate_source"] == "imu":
            return force, rate
        if self._previous is None or self._previous.shape != force.shape:
            self.reset(body)
        raw = (force - self._previous) / self.period
        tau = self.settings["rate_filter_time"]
        self._rate = self._rate + (self.period / (tau + self.period)) * (raw - self._rate)
        self._previous = force
        return force, self._rate.copy()

    def rest_request(self, pose):
        """Requested forces F_r (4,) [N] of the body at rest (zero rates) at pose (heave, roll, pitch)."""
        body = BodyMeasurement.from_vectors(np.asarray(pose, dtype=float)[None, :])
        (u, _) = self.modal_demand(body)
        return self.allocation.forces(*u)[0]


class SynergeticBodyLaw(BodyLawBase):
    """The paper's upper level (eq. 19 to 22): each body mode follows psi'' + l_a psi' + l_b psi = 0."""

    SETTINGS = (
        Setting("lambda1", 10.0, "1/s", "heave damping lambda1 of psi_z'' + lambda1 psi_z' + lambda2 psi_z = 0 "
                "(Table 1)", low=0.0, low_open=True),
        Setting("lambda2", 25.0, "1/s^2", "heave stiffness lambda2 (Table 1)", low=0.0, low_open=True),
        Setting("lambda3", 10.0, "1/s", "pitch damping lambda3 (Table 1)", low=0.0, low_open=True),
        Setting("lambda4", 25.0, "1/s^2", "pitch stiffness lambda4 (Table 1)", low=0.0, low_open=True),
        Setting("lambda5", 10.0, "1/s", "roll damping lambda5 (Table 1)", low=0.0, low_open=True),
        Setting("lambda6", 25.0, "1/s^2", "roll stiffness lambda6 (Table 1)", low=0.0, low_open=True),
        Setting("heave_ref", 0.0, "m", "body height reference z_ref (the paper's z_r), z up", low=-0.1, high=0.1),
        Setting("roll_ref", 0.0, "rad", "roll reference theta_ref, left side up", low=-0.2, high=0.2),
        Setting("pitch_ref", 0.0, "rad", "pitch reference phi_ref, front up (paper's sign)", low=-0.2, high=0.2),
    ) + RATE_SETTINGS

    def modal_demand(self, body):
        s = self.settings
        m, ix, iy, g = self.mass, self.roll_inertia, self.pitch_inertia, self.gravity
        u_z = m * (g + s["lambda2"] * (s["heave_ref"] - body.heave) - s["lambda1"] * body.heave_rate)
        du_z = m * (-s["lambda2"] * body.heave_rate - s["lambda1"] * body.heave_acc)
        cos_t = np.cos(body.roll)
        u_t = ix * (s["lambda6"] * (s["roll_ref"] - body.roll) - s["lambda5"] * body.roll_rate) / cos_t
        du_t = (ix * (-s["lambda6"] * body.roll_rate - s["lambda5"] * body.roll_acc) / cos_t
                + u_t * np.tan(body.roll) * body.roll_rate)
        cos_p = np.cos(body.pitch)
        u_p = iy * (s["lambda4"] * (s["pitch_ref"] - body.pitch) - s["lambda3"] * body.pitch_rate) / cos_p
        du_p = (iy * (-s["lambda4"] * body.pitch_rate - s["lambda3"] * body.pitch_acc) / cos_p
                + u_p * np.tan(body.pitch) * body.pitch_rate)
        return (u_z, u_t, u_p), (du_z, du_t, du_p)
