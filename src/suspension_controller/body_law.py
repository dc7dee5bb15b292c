"""Upper level: the synergetic body law (docs/model.md eq. 19 to 22, z up) and the allocation of the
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

Option ``heave_reference: ground`` [reconstructed, not the paper's]: the heave law holds the
body's height above the road instead of its absolute height, so that a ramp or a hill does not
run the strokes out. The heave in eq. 19 is replaced by the suspension deflection at the centre
of mass, from the four strokes:

    D = sum_i w_i Δz_i(s_c,i),   z_s -> z_ref + D - D_0,   z_s' -> sum_i w_i s_c,i' / (dl3/dΔz)_i

with w_i = F_i / W the corners' shares of the static load split (sum w_i x_i = sum w_i y_i = 0
cancels roll and pitch in eq. 5), Δz(s_c) the inverse of eq. 4 and D_0 the deflection at rest with
the body at the references (the controller's model, static split). z_s'' in F_r' stays the
body's (the wheels' acceleration is not measured). At rest on a flat road both references give
the same pose. The law has no integral action, so a payload sags the body by about
Δm g / (M lambda2) with either; the ground reference, holding the deflection, moves the strokes
further by the tyres' extra deflection. What it costs: below the heave loop's 0.8 Hz the body
follows the road, so it gives up most of the comfort gain of the absolute reference
(docs/controllers.md).

Each law's tick is one numba kernel over the batch (`_synergetic_kernel` here,
`skyhook._skyhook_kernel`) that computes the modal demands and allocates them with `allocate`.
"""

import math

import numpy as np

from suspension_params import POSITIVE
from suspension_plant import equilibrium
from suspension_plant import parameters as P
from suspension_plant.equilibrium import allocation_matrix
from suspension_plant.geometry import cylinder_kinematics
from suspension_plant.jit import njit

from .actuator_model import dz_from_stroke
from .settings import resolve, setting
from .signals import ALL_CORNERS, BodyMeasurement

RATE_SETTINGS = (
    setting("rate_source", "imu", "", "where F_r' comes from: analytic from the measured body accelerations "
            "(imu) or a low-pass filtered difference of F_r (difference)", choices=("imu", "difference")),
    setting("rate_filter_time", 0.005, "s", "time constant of the low-pass on the differenced F_r "
            "(rate_source = difference only); 0 = raw difference", min=0.0, max=1.0),
)


@njit(cache=True)
def allocate(inverse, u_z, u_theta, u_phi, out, b):
    """Row b of out (B, 4) <- the four strut forces [N] of the modal demands u_z [N], u_theta,
    u_phi [N m] (eq. 2, 23), with `inverse` the inverse (4, 4) of the allocation matrix."""
    for j in range(4):
        out[b, j] = u_z * inverse[j, 0] + u_theta * inverse[j, 1] + u_phi * inverse[j, 2]


@njit(cache=True)
def _allocate_kernel(inverse, u_z, u_theta, u_phi, out):
    """out (B, 4) <- `allocate` of the modal demands (B,)."""
    for b in range(out.shape[0]):
        allocate(inverse, u_z[b], u_theta[b], u_phi[b], out, b)


@njit(cache=True)
def _filter_rate(force, previous, rate, period, gain):
    """Option rate_source = difference: rate (B, 4) <- rate + gain ((force - previous) / period - rate),
    the low-pass filtered difference of F_r over one period; then previous (B, 4) <- force."""
    for b in range(force.shape[0]):
        for j in range(force.shape[1]):
            raw = (force[b, j] - previous[b, j]) / period
            rate[b, j] = rate[b, j] + gain * (raw - rate[b, j])
            previous[b, j] = force[b, j]


class Allocation:
    """Modal demands (u_z [N], u_theta [N m], u_phi [N m]) -> four strut forces [N] (eq. 2, 23).

    The 4x4 matrix is `suspension_plant.equilibrium.allocation_matrix` on the model's corner
    positions; its inverse is formed once (it is constant and well conditioned).
    """

    def __init__(self, model):
        self.matrix = allocation_matrix(model["vehicle.corner_x"], model["vehicle.corner_y"])
        self.inverse = np.linalg.inv(self.matrix)

    def forces(self, u_z, u_theta, u_phi):
        """(..., 4) strut forces for modal demands of any one shape (or scalars)."""
        u = np.broadcast_arrays(*(np.asarray(v, float) for v in (u_z, u_theta, u_phi)))
        out = np.empty((u[0].size, 4))
        _allocate_kernel(self.inverse, *(v.ravel() for v in u), out)
        return out.reshape(u[0].shape + (4,))


class BodyLawBase:
    """Common part of body laws: settings, allocation, the F_r' source, reset and rest.

    A subclass defines `SETTINGS` (its own + RATE_SETTINGS), `KERNEL` (its tick: F_r and the
    analytic F_r' of a batch, see `_synergetic_kernel`) and in `__init__` the float vector
    `constants` the kernel reads. A law whose `uses_strokes` is true reads the strokes of the
    measurement (through `heave_signals`) and takes them in `rest_request`.
    """

    SETTINGS = RATE_SETTINGS
    KERNEL = None
    uses_strokes = False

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
        self.constants = None
        self.difference = self.settings["rate_source"] == "difference"
        self._filter_gain = self.period / (self.settings["rate_filter_time"] + self.period)
        self._previous = None
        self._rate = None

    def heave_signals(self, body):
        """(heave, heave rate, heave acceleration) (B,) the kernel works on: the body's own."""
        return body.heave, body.heave_rate, body.heave_acc

    def _forces(self, body):
        """(F_r, analytic F_r') (B, 4) of the law's kernel."""
        force = np.empty((len(body.heave), 4))
        rate = np.empty_like(force)
        heave, heave_rate, heave_acc = self.heave_signals(body)
        self.KERNEL(self.constants, heave, body.roll, body.pitch, heave_rate, body.roll_rate,
                    body.pitch_rate, heave_acc, body.roll_acc, body.pitch_acc, self.allocation.inverse,
                    force, rate)
        return force, rate

    def reset(self, body):
        """Initialise the F_r' filter (rate_source = difference) from the current measurement
        (bumpless take-over); nothing to do with the IMU's rate."""
        if not self.difference:
            return
        self._previous, self._rate = self._forces(body)
        self._rate[~np.isfinite(self._rate)] = 0.0

    def step(self, body):
        """One control tick: (requested_force F_r (B, 4) [N], requested_force_rate F_r' (B, 4) [N/s])."""
        force, rate = self._forces(body)
        if not self.difference:
            return force, rate
        if self._previous is None or self._previous.shape != force.shape:
            self.reset(body)
        _filter_rate(force, self._previous, self._rate, self.period, self._filter_gain)
        return force, self._rate.copy()

    def rest_request(self, pose, stroke=None):
        """Requested forces F_r (4,) [N] of the body at rest (zero rates) at pose (heave, roll, pitch)
        and, for a law that `uses_strokes`, strokes (4,) [m]."""
        stroke = None if stroke is None else np.asarray(stroke, dtype=float)[None, :]
        return self._forces(BodyMeasurement.from_vectors(np.asarray(pose, dtype=float)[None, :], stroke=stroke))[0][0]


#: indices of `SynergeticBodyLaw.constants`
(MASS, ROLL_INERTIA, PITCH_INERTIA, GRAVITY, LAMBDA1, LAMBDA2, LAMBDA3, LAMBDA4, LAMBDA5, LAMBDA6, HEAVE_REF,
 ROLL_REF, PITCH_REF, N_CONSTANTS) = range(14)


@njit(cache=True)
def _synergetic_kernel(k, heave, roll, pitch, heave_rate, roll_rate, pitch_rate, heave_acc, roll_acc, pitch_acc,
                       inverse, force, rate):
    """One tick of the synergetic body law for a batch: the body measurement (B,) (pose, rates,
    accelerations), k (N_CONSTANTS,) the law's constants, inverse (4, 4) the allocation's;
    writes F_r [N] and F_r' [N/s] (B, 4), F_r' analytic from the measured accelerations."""
    for b in range(heave.shape[0]):
        u_z = k[MASS] * (k[GRAVITY] + k[LAMBDA2] * (k[HEAVE_REF] - heave[b]) - k[LAMBDA1] * heave_rate[b])
        du_z = k[MASS] * (-k[LAMBDA2] * heave_rate[b] - k[LAMBDA1] * heave_acc[b])
        cos_t = math.cos(roll[b])
        u_t = k[ROLL_INERTIA] * (k[LAMBDA6] * (k[ROLL_REF] - roll[b]) - k[LAMBDA5] * roll_rate[b]) / cos_t
        du_t = (k[ROLL_INERTIA] * (-k[LAMBDA6] * roll_rate[b] - k[LAMBDA5] * roll_acc[b]) / cos_t
                + u_t * math.tan(roll[b]) * roll_rate[b])
        cos_p = math.cos(pitch[b])
        u_p = k[PITCH_INERTIA] * (k[LAMBDA4] * (k[PITCH_REF] - pitch[b]) - k[LAMBDA3] * pitch_rate[b]) / cos_p
        du_p = (k[PITCH_INERTIA] * (-k[LAMBDA4] * pitch_rate[b] - k[LAMBDA3] * pitch_acc[b]) / cos_p
                + u_p * math.tan(pitch[b]) * pitch_rate[b])
        allocate(inverse, u_z, u_t, u_p, force, b)
        allocate(inverse, du_z, du_t, du_p, rate, b)


@njit(cache=True)
def _ground_heave(stroke, stroke_rate, weights, l1, l2, deflection, rate):
    """deflection, rate (B,) <- sum_i w_i Δz_i [m] and sum_i w_i Δz_i' [m/s] of the strokes and
    stroke rates (B, 4), Δz_i by the inverse of eq. 4 and Δz_i' = s_c,i' / (dl3/dΔz)."""
    for b in range(stroke.shape[0]):
        deflection[b] = 0.0
        rate[b] = 0.0
        for i in range(4):
            dz = dz_from_stroke(stroke[b, i], l1, l2)
            deflection[b] += weights[i] * dz
            rate[b] += weights[i] * stroke_rate[b, i] / cylinder_kinematics(dz, l1, l2)[1]


class SynergeticBodyLaw(BodyLawBase):
    """The paper's upper level (eq. 19 to 22): each body mode follows psi'' + l_a psi' + l_b psi = 0."""

    SETTINGS = (
        setting("lambda1", 10.0, "1/s", "heave damping lambda1 of psi_z'' + lambda1 psi_z' + lambda2 psi_z = 0 "
                "(Table 1)", **POSITIVE),
        setting("lambda2", 25.0, "1/s^2", "heave stiffness lambda2 (Table 1)", **POSITIVE),
        setting("lambda3", 10.0, "1/s", "pitch damping lambda3 (Table 1)", **POSITIVE),
        setting("lambda4", 25.0, "1/s^2", "pitch stiffness lambda4 (Table 1)", **POSITIVE),
        setting("lambda5", 10.0, "1/s", "roll damping lambda5 (Table 1)", **POSITIVE),
        setting("lambda6", 25.0, "1/s^2", "roll stiffness lambda6 (Table 1)", **POSITIVE),
        setting("heave_ref", 0.0, "m", "body height reference z_ref (the paper's z_r), z up", min=-0.1, max=0.1),
        setting("roll_ref", 0.0, "rad", "roll reference theta_ref, left side up", min=-0.2, max=0.2),
        setting("pitch_ref", 0.0, "rad", "pitch reference phi_ref, front up (paper's sign)", min=-0.2, max=0.2),
        setting("heave_reference", "absolute", "", "what the heave law holds at heave_ref: the body's absolute "
                "height (absolute, the paper's eq. 19) or its height above the road, the suspension deflection at "
                "the centre of mass from the four strokes, against its value at rest at the references (ground) "
                "[reconstructed]; ground needs the strokes, which the graph's body node does not receive",
                choices=("absolute", "ground")),
    ) + RATE_SETTINGS

    KERNEL = staticmethod(_synergetic_kernel)

    def __init__(self, model, settings, period, corners=ALL_CORNERS):
        super().__init__(model, settings, period, corners)
        s = self.settings
        self.constants = np.array([self.mass, self.roll_inertia, self.pitch_inertia, self.gravity]
                                  + [s[f"lambda{i}"] for i in range(1, 7)]
                                  + [s["heave_ref"], s["roll_ref"], s["pitch_ref"]])
        self.uses_strokes = s["heave_reference"] == "ground"
        if self.uses_strokes:
            p = P.pack(model)
            loads = equilibrium.static_loads(p)
            self.weights = loads / loads.sum()
            self.arms = (p[P.L1], p[P.L2])
            rest = equilibrium.static_deflections(p, (s["heave_ref"], s["roll_ref"], s["pitch_ref"]), loads)
            self.rest_deflection = float(self.weights @ rest)

    def heave_signals(self, body):
        """The body's heave signals, or with heave_reference = ground (module doc) z_ref + D - D_0,
        D' from the strokes and the body's z_s''."""
        if not self.uses_strokes:
            return super().heave_signals(body)
        if body.stroke is None or body.stroke_rate is None:
            raise ValueError("heave_reference = ground reads the four strokes, which this body measurement "
                             "does not have (the graph's body node does not receive them)")
        deflection, rate = np.empty(body.batch), np.empty(body.batch)
        _ground_heave(np.asarray(body.stroke, dtype=float), np.asarray(body.stroke_rate, dtype=float),
                      self.weights, *self.arms, deflection, rate)
        return self.settings["heave_ref"] + deflection - self.rest_deflection, rate, body.heave_acc
