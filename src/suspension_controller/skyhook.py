"""Baseline: the textbook skyhook car. At each corner a passive spring and damper on the strut
stroke, plus a modal skyhook damper on the body's absolute rates; both are realised by the
sliding law's lower level as a force tracker, so that a comparison with the sliding controller
isolates the upper level.

Upper level (`SkyhookBodyLaw`, the body node):

    F_r = static load split + allocation of (-c_z z_s', -c_theta theta', -c_phi phi')

with the body rates taken in the inertial frame (the "sky"): heave rate and Euler-angle rates
of the body, as the body node measures them, not rates relative to the wheels.

Lower level (`SkyhookStrutLaw`, one per strut node): the sliding law tracking

    F_r - k_i s_c - c_i s_c'

so each strut carries its share of the static split at mid-stroke (s_c = 0, the most travel both
ways) and a load the body law does not know about (a payload) is carried by the springs.

Spring and damper from the controller's own model of the car [reconstructed tuning rule]: corner
i carries the share m_i = F_i / g of the body (F_i the static load split), and its spring is
chosen so that m_i on the spring in series with its tyre (stiffness k_t,i at the static load)
has the frequency f of `skyhook.spring_frequency`:

    k_ride,i = m_i omega^2,   k_w,i = k_ride,i k_t,i / (k_t,i - k_ride,i)   (at the wheel, omega = 2 pi f)
    c_w,i = 2 zeta m_i omega (k_w,i / k_ride,i)^2                            (zeta: spring_damping_ratio)

The damper's factor (k_w / k_ride)^2 is the tyre's: in series with it (massless wheel, light
damping) a damper c_w reaches the body as c_w (k_t / (k_t + k_w))^2 = c_w (k_ride / k_w)^2, so the
body's share is damped at zeta on its mode. Without it (the quarter-car rule c = 2 zeta sqrt(k m)
with a rigid tyre) the realistic preset's heave mode came out at 0.21 for zeta = 0.3; with it,
fitted to the response to a payload step (dead zone off, no skyhook), 1.34 Hz at 0.32. Then, on
the stroke, k_i = k_w,i / R, c_i = c_w,i / R with R = dl3/dΔz at mid-stroke (the strut force
acts on the body, so a stroke change R Δz gives the force change k_i R Δz). Springs in proportion
to the corner loads leave heave, roll and pitch uncoupled (the static split has no moments, and
its front pair none about x), with the body modes

    f_heave = f,   f_roll = f sqrt(sum m_i y_i^2 / I_x),   f_pitch = f sqrt(sum m_i x_i^2 / I_y)

(1.30, 1.61 and 1.50 Hz with Table 1's body at f = 1.3 Hz), and a payload at the centre of mass
sinks the body by Δm g / (M (2 pi f)^2), 8.4 mm per 100 kg, without pitch or roll.

The skyhook gains follow the same rule on each mode, c = 2 zeta_sky I omega_mode = 2 zeta_sky
omega sqrt(I J) with I the modal mass or inertia and J = sum m_i (heave), sum m_i y_i^2 (roll),
sum m_i x_i^2 (pitch): `skyhook.damping_ratio` 0.4 on top of the springs' 0.3 makes about 0.7.
The body law reads the body_controller section only, so `body_controller.skyhook.heave_frequency`
is its own copy of the spring frequency (the defaults are equal).

The barrier a tan(...) of the sliding law stays (a pi / (2 s_c,max) near mid-stroke: 3.5 kN/m
a strut on the paper preset, 1.8 kN/m on the realistic one, against the springs' 34 to 89 kN/m).
The damper's own rate c_i s_c'' is not measured and not fed forward: the damper force follows
through psi's first-order convergence, T_L = 10 ms.
"""

import math

import numpy as np

from suspension_params import POSITIVE
from suspension_plant import equilibrium
from suspension_plant import parameters as P
from suspension_plant.geometry import cylinder_kinematics
from suspension_plant.jit import njit

from .actuator_model import as_shape
from .body_law import RATE_SETTINGS, BodyLawBase, allocate
from .settings import setting
from .sliding import SLIDING_SETTINGS, SlidingStrutLaw

SPRING_FREQUENCY = 1.3  # [Hz] a passenger car's body heave frequency [reconstructed]


def corner_masses(model):
    """Each corner's share m_i = F_i / g [kg] (4,) of the body, F_i the static load split."""
    p = P.pack(model)
    return equilibrium.static_loads(p) / p[P.GRAVITY]


def body_modes(model, frequency):
    """(heave, roll, pitch) frequencies [Hz] of the body on springs in proportion to the corner
    loads that give heave `frequency` [Hz] (see module doc)."""
    m = corner_masses(model)
    x, y = (np.asarray(model[k], dtype=float) for k in ("vehicle.corner_x", "vehicle.corner_y"))
    return (frequency, frequency * math.sqrt(m @ y ** 2 / model["vehicle.roll_inertia"]),
            frequency * math.sqrt(m @ x ** 2 / model["vehicle.pitch_inertia"]))


def passive_rates(model, frequency, damping_ratio):
    """(k (4,) [N/m], c (4,) [N s/m]) of the passive springs and dampers on the strut strokes,
    body force per stroke and per stroke rate, by the rule of the module doc. ValueError if a
    tyre is too soft for the frequency (k_ride >= k_t)."""
    p = P.pack(model)
    masses = corner_masses(model)
    ride = masses * (2.0 * math.pi * frequency) ** 2
    tyre = np.array([equilibrium.tyre_rate(p, w + p[P.WHEEL_MASS] * p[P.GRAVITY]) for w in masses * p[P.GRAVITY]])
    if np.any(ride >= tyre):
        raise ValueError(f"skyhook.spring_frequency = {frequency} Hz: the tyres ({np.min(tyre):.0f} N/m) are "
                         "too soft for springs of that frequency")
    wheel = ride * tyre / (tyre - ride)
    ratio = cylinder_kinematics(0.0, p[P.L1], p[P.L2])[1]
    omega = 2.0 * math.pi * frequency
    return wheel / ratio, 2.0 * damping_ratio * masses * omega * (wheel / ride) ** 2 / ratio


def skyhook_gains(model, damping_ratio, frequency):
    """(c_z [N s/m], c_theta [N m s/rad], c_phi [N m s/rad]): 2 zeta omega sqrt(I J) per mode."""
    m = corner_masses(model)
    x, y = (np.asarray(model[k], dtype=float) for k in ("vehicle.corner_x", "vehicle.corner_y"))
    omega = 2.0 * math.pi * frequency
    return tuple(2.0 * damping_ratio * omega * math.sqrt(inertia * modal)
                 for inertia, modal in ((model["vehicle.body_mass"], m.sum()),
                                        (model["vehicle.roll_inertia"], m @ y ** 2),
                                        (model["vehicle.pitch_inertia"], m @ x ** 2)))


#: indices of `SkyhookBodyLaw.constants`
WEIGHT, HEAVE_DAMPING, ROLL_DAMPING, PITCH_DAMPING, N_CONSTANTS = range(5)


@njit(cache=True)
def _skyhook_kernel(k, heave, roll, pitch, heave_rate, roll_rate, pitch_rate, heave_acc, roll_acc, pitch_acc,
                    inverse, force, rate):
    """One tick of the skyhook body law for a batch: the body measurement (B,) (the pose is not
    used), k (N_CONSTANTS,) the weight M g and the gains, inverse (4, 4) the allocation's; writes
    F_r [N] and F_r' [N/s] (B, 4), F_r' from the measured accelerations."""
    for b in range(heave.shape[0]):
        allocate(inverse, k[WEIGHT] - k[HEAVE_DAMPING] * heave_rate[b], -k[ROLL_DAMPING] * roll_rate[b],
                 -k[PITCH_DAMPING] * pitch_rate[b], force, b)
        allocate(inverse, -k[HEAVE_DAMPING] * heave_acc[b], -k[ROLL_DAMPING] * roll_acc[b],
                 -k[PITCH_DAMPING] * pitch_acc[b], rate, b)


class SkyhookBodyLaw(BodyLawBase):
    """Modal skyhook: static load split plus skyhook damping forces on heave, roll and pitch."""

    SETTINGS = (
        setting("skyhook.damping_ratio", 0.4, "", "skyhook damping ratio zeta on each body mode of the passive "
                "springs (c = 2 zeta omega sqrt(I J), see docs/controllers.md); 0.4 on the springs' 0.3", min=0.0),
        setting("skyhook.heave_frequency", SPRING_FREQUENCY, "Hz", "body heave frequency on the passive springs "
                "the gains are tuned on; roll and pitch follow from the load split and inertias (keep equal to "
                "strut_controller.skyhook.spring_frequency)", **POSITIVE),
    ) + RATE_SETTINGS

    KERNEL = staticmethod(_skyhook_kernel)

    def __init__(self, model, settings, period, corners=(0, 1, 2, 3)):
        super().__init__(model, settings, period, corners)
        s = self.settings
        self.gains = skyhook_gains(model, s["skyhook.damping_ratio"], s["skyhook.heave_frequency"])
        self.constants = np.array((self.mass * self.gravity,) + self.gains)


@njit(cache=True)
def _passive_request(stiffness, damping, stroke, stroke_rate, previous_rate, predict, force, force_rate,
                     out_force, out_rate):
    """out_force, out_rate (B, C) <- F_r - k s_c - c s_c' and F_r' - k s_c' (s_c' held as the
    sliding law holds it: extrapolated half a period with `predict`, from previous_rate (B, C));
    stiffness, damping (C,)."""
    for b in range(stroke.shape[0]):
        for c in range(stroke.shape[1]):
            rate = stroke_rate[b, c]
            held = rate + 0.5 * (rate - previous_rate[b, c]) if predict else rate
            out_force[b, c] = force[b, c] - stiffness[c] * stroke[b, c] - damping[c] * rate
            out_rate[b, c] = force_rate[b, c] - stiffness[c] * held


class SkyhookStrutLaw(SlidingStrutLaw):
    """The sliding strut law tracking F_r plus the corner's passive spring and damper (module doc)."""

    SETTINGS = SLIDING_SETTINGS + (
        setting("skyhook.spring_frequency", SPRING_FREQUENCY, "Hz", "body heave frequency the passive springs "
                "give: each corner's spring, in series with its tyre, carries its share of the body at this "
                "frequency [reconstructed: a passenger car's]", **POSITIVE),
        setting("skyhook.spring_damping_ratio", 0.3, "", "damping ratio the passive dampers give each corner's "
                "share of the body through its tyre, c = 2 zeta m omega (k_w / k_ride)^2 at the wheel", min=0.0),
    )

    def __init__(self, model, settings, period, corners=(0, 1, 2, 3)):
        super().__init__(model, settings, period, corners)
        s = self.settings
        stiffness, damping = passive_rates(model, s["skyhook.spring_frequency"], s["skyhook.spring_damping_ratio"])
        self.stiffness = np.ascontiguousarray(stiffness[list(self.corners)])
        self.damping = np.ascontiguousarray(damping[list(self.corners)])

    def step(self, strut, requested_force, requested_force_rate):
        """Valve flow command u (B, C) [m^3/s] tracking F_r - k s_c - c s_c'."""
        stroke, rate, _, _ = self._measured(strut)
        shape = stroke.shape
        force, force_rate = np.empty(shape), np.empty(shape)
        _passive_request(self.stiffness, self.damping, stroke, rate, self._previous_rate, self.predict,
                         as_shape(requested_force, shape), as_shape(requested_force_rate, shape), force, force_rate)
        return super().step(strut, force, force_rate)

    def rest_force(self, requested_force, stroke):
        """Ideal strut force [N] at rest: F_r - k s_c - a tan(...)."""
        return super().rest_force(requested_force, stroke) - self.stiffness * np.asarray(stroke, float)
