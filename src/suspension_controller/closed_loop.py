"""The closed loop of one controller on the car: its laws for all four corners built from a
configuration (`ControllerSet`), the check that a configuration's settings are ones its laws
accept, and the rest state the closed loop starts from (`closed_loop_equilibrium`). Plain numpy /
scipy: the batch simulator, the ROS nodes and the sweeps all start from these."""

import re
from dataclasses import dataclass

import numpy as np

from suspension_plant import equilibrium
from suspension_plant import parameters as P
from suspension_plant.geometry import cylinder_kinematics, design_length

from . import registry
from .settings import BODY_SECTION, STRUT_SECTION, controller_model, own_settings
from .signals import BodyMeasurement, StrutMeasurement


class SettingRefused(ValueError):
    """A controller law refuses a configuration's setting; the message names the key(s)."""


@dataclass
class ControllerSet:
    """The laws of one controller for all four corners, built from a configuration."""

    name: str
    body: object
    strut: object

    @classmethod
    def build(cls, config, name):
        """Body and strut law of controller `name`, each with its own model of the vehicle
        (`model.*` overrides in its section) and settings from the config. A setting a law
        refuses (a cross-check the schema's ranges cannot make, e.g. T_L below the control period)
        raises SettingRefused naming the section's keys the law's reason mentions."""
        spec = registry.get(name)
        period = 1.0 / config.shared["control_rate_hz"]
        laws = []
        for section, make in ((BODY_SECTION, spec.make_body_law), (STRUT_SECTION, spec.make_strut_law)):
            loaded = config.nodes.get(section, {})
            given = spec.own_section(section, loaded)
            try:
                laws.append(make(controller_model(config.shared, given), own_settings(given), period))
            except (ValueError, KeyError) as exc:
                # the key as the configuration holds it: scoped to this controller, or not
                keys = [f"{section}.{name}.{s.key}" if f"{name}.{s.key}" in loaded else f"{section}.{s.key}"
                        for s in spec.settings_table(section)
                        if re.search(rf"(?<![\w.]){re.escape(s.key)}(?![\w])", str(exc))]
                raise SettingRefused(f"{', '.join(keys) or section}: refused by controller {name!r}: {exc}") from None
        return cls(name, *laws)

    def step(self, y):
        """Valve commands (B, 4) [m^3/s] for the plant outputs y (B, N_OUT) of this tick."""
        request = (None, None) if self.body is None else self.body.step(BodyMeasurement.from_outputs(y))
        return self.strut.step(StrutMeasurement.from_outputs(y), *request)


def check_controllers(config, names, graph=False):
    """SettingRefused (naming the key) if a law of a controller in `names` refuses the configuration's
    settings; unknown names are left to the caller. Commands call it before anything runs, since
    the equilibrium and the graph's nodes would otherwise meet the refusal as a traceback. With
    `graph`, a body law that reads the strokes is refused too: the graph's body node has none."""
    for name in dict.fromkeys(names):
        if name in registry.names():
            laws = ControllerSet.build(config, name)
            if graph and getattr(laws.body, "uses_strokes", False):
                raise SettingRefused(f"{BODY_SECTION}: the body law of controller {name!r} reads the strokes with "
                                     "these settings (built-ins: heave_reference = ground), which the graph's body "
                                     "node does not receive; simulate and sweep offer it")


def closed_loop_equilibrium(config, controller, road=None):
    """Initial state (N_STATE,), its ideal strut forces (4,) and body pose (3,) at which the
    closed loop of `controller` rests with its wheels on road heights `road` (4,) [m] (default
    flat at 0; docs/model.md: the barrier leaves the body a few millimetres below its reference).
    A controller without a rest law (passive) rests at the references (0, 0, 0) with the static
    load split."""
    p = P.pack(config.shared)
    spec = registry.get(controller)
    body_section = spec.own_section(BODY_SECTION, config.nodes.get(BODY_SECTION, {}))
    strut_section = spec.own_section(STRUT_SECTION, config.nodes.get(STRUT_SECTION, {}))
    model = controller_model(config.shared, strut_section)
    body_model = controller_model(config.shared, body_section)

    def rest(pose, strokes):  # at the period the laws run at (as ControllerSet builds them), not the models'
        return spec.rest_forces(pose, strokes, body_model, own_settings(body_section),
                                own_settings(strut_section), period=1.0 / config.shared["control_rate_hz"],
                                strut_model=model)

    road = np.zeros(4) if road is None else np.asarray(road, dtype=float)
    if rest(np.zeros(3), np.zeros(4)) is None:
        x, forces = equilibrium.static_state(p, road=road)
        return x, forces, np.zeros(3)

    def forces_at(pose):
        # per corner, the stroke depends on the wheel height, which depends on the force carried:
        # a few fixed-point passes converge since the barrier is soft against the tyre
        forces = equilibrium.static_loads(p)
        for _ in range(50):
            strokes = _strokes(p, pose, forces, road)
            new = np.asarray(rest(pose, strokes), dtype=float)
            if np.max(np.abs(new - forces)) < 1e-9 * np.max(np.abs(forces)):
                return new
            forces = new
        return forces

    def residual(pose):
        f = forces_at(pose)
        x = p[P.CORNER_X:P.CORNER_X + 4]
        y = p[P.CORNER_Y:P.CORNER_Y + 4]
        weight = p[P.BODY_MASS] * p[P.GRAVITY]
        return np.array([(f.sum() - weight) / weight, (y @ f) / weight, (x @ f) / weight])

    from scipy.optimize import root  # at use: a node that never solves starts faster
    try:
        sol = root(residual, np.zeros(3), method="hybr", tol=1e-13)
        worst = np.max(np.abs(residual(sol.x)))
        if worst > 1e-10:  # relative to the weight: below a milligram-force
            raise ValueError(f"residual {worst:.1e} of the weight: {sol.message}")
        forces = forces_at(sol.x)
        x, forces = equilibrium.static_state(p, *sol.x, strut_forces=forces, road=road)
    except ValueError as exc:  # a wheel unloaded or a stroke beyond its limit on the way
        raise NoEquilibrium(f"controller {controller!r} has no closed-loop rest state within the strokes "
                            f"and tyre loads of this car (its own model may be far from the plant): {exc}") from None
    return x, forces, sol.x


class NoEquilibrium(RuntimeError):
    """The closed loop of a controller cannot rest on this car (e.g. its model's mass is far off)."""


def equilibria(config, controller, road0):
    """Closed-loop equilibria (B, N_STATE) and static forces (B, 4) for first road samples (B, 4)."""
    starts = [closed_loop_equilibrium(config, controller, r)[:2] for r in np.atleast_2d(road0)]
    return np.array([s[0] for s in starts]), np.array([s[1] for s in starts])


def _strokes(p, pose, forces, road):
    return np.array([cylinder_kinematics(dz, p[P.L1], p[P.L2])[0] - design_length(p[P.L1], p[P.L2])
                     for dz in equilibrium.static_deflections(p, pose, forces, road)])


def rest_requests(config, controller):
    """The forces F_r (4,) [N] the body law of `controller` requests of the struts with the car at
    rest in its closed-loop equilibrium on a flat road (what a strut tracks without its body law)."""
    spec = registry.get(controller)
    _, forces, pose = closed_loop_equilibrium(config, controller)
    body = spec.own_section(BODY_SECTION, config.nodes.get(BODY_SECTION, {}))
    law = spec.make_body_law(controller_model(config.shared, body), own_settings(body),
                             1.0 / config.shared["control_rate_hz"])
    strokes = _strokes(P.pack(config.shared), pose, forces, np.zeros(4))
    return np.asarray(registry.body_rest_request(law, pose, strokes), dtype=float)
