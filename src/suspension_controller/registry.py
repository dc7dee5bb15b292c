"""The controllers the bench offers, by name, and the contract for adding one.

A controller is a `ControllerSpec`: a name, a description, an upper-level body law class (or
None) and a lower-level strut law class. Every law class follows one contract:

* ``SETTINGS``: a class attribute, tuple of `suspension_params.Param` made with
  `settings.setting` (key, default, unit, description, range). A body law reads the
  ``body_controller`` section, a strut law the ``strut_controller`` section (flat dicts, dotted
  keys). A key shared by several controllers must mean the same thing (registration refuses two
  different `Param`s under one key). A section's ``<controller>.<key>`` entries hold for that
  controller only (`ControllerSpec.own_section`), so that two controllers can be compared with
  different settings of one key.
* ``Law(model, settings, period, corners)``: `model` is the controller's OWN flat model of the
  vehicle (`settings.controller_model`: the shared configuration with the section's
  ``model.<key>`` overrides) and the only place it may take vehicle parameters from;
  `settings` a (partial) flat section, missing keys take their defaults; `period` the control
  period [s]; `corners` the corner indices it serves (a body law serves all four).
* ``step(...)``, once per control period, takes only what its node receives over the network
  and returns its output:
  body law ``step(body: BodyMeasurement) -> (requested_force (B, 4) [N], requested_force_rate (B, 4) [N/s])``;
  strut law ``step(strut: StrutMeasurement, requested_force (B, C), requested_force_rate (B, C))
  -> valve flow command (B, C) [m^3/s]`` for its own C corners only (None, None when the spec
  has no body law).
* ``reset(...)`` takes the same inputs as ``step`` and initialises the internal state (filters,
  estimates) from them, so that a law taking over mid-run gives no jump. ``step`` without a
  prior ``reset`` resets itself first.
* rest behaviour, for the equilibrium solver: a body law has ``rest_request(pose (3,)) ->
  F_r (4,)`` (forces requested at rest, zero rates), a strut law ``rest_force(requested_force,
  stroke) -> ideal strut force`` the closed loop settles to (or None: any pose is at rest);
  `ControllerSpec.rest_forces` combines them. A body law that reads the strokes of its
  measurement (``BodyMeasurement.stroke``) says so with a true attribute ``uses_strokes`` and
  takes them as ``rest_request(pose, stroke (4,))``; the graph's body node receives no strokes,
  so ``run`` refuses such a law (`closed_loop.check_controllers`).

Adding a controller: write the law class(es) in one module (copy `template.py`), then either
``registry.register(ControllerSpec(name, description, body_law, strut_law))`` in
`_register_builtins` below (a built-in), or, in a package of your own, an entry point in group
`PLUGIN_GROUP` whose object is the `ControllerSpec` (`load_plugins`, which every command and
every node process calls; docs/controllers.md). The CLI, the batch simulator and the ROS graph
then offer it under its name, and the configuration schema (`suspension_config.schema`, built
from the registry when asked) validates its settings.
"""

from dataclasses import dataclass, replace
from importlib.metadata import entry_points

import numpy as np

from .adaptive import AdaptiveStrutLaw
from .body_law import SynergeticBodyLaw
from .passive import PassiveStrutLaw
from .settings import BODY_SECTION, MODEL_PREFIX, STRUT_SECTION, resolve
from .signals import ALL_CORNERS
from .skyhook import SkyhookBodyLaw, SkyhookStrutLaw
from .sliding import SlidingStrutLaw


@dataclass(frozen=True)
class ControllerSpec:
    """One controller: its name, a one-line description, body law class (or None), strut law class."""

    name: str
    description: str
    body_law: type | None
    strut_law: type

    def settings_table(self, section):
        """The settings (`Param`s) of a section ("body_controller" or "strut_controller"), tuple."""
        if section == BODY_SECTION:
            return () if self.body_law is None else tuple(self.body_law.SETTINGS)
        if section == STRUT_SECTION:
            return tuple(self.strut_law.SETTINGS)
        raise ValueError(f"unknown section {section!r}; expected {BODY_SECTION!r} or {STRUT_SECTION!r}")

    def own_section(self, section, given):
        """Flat controller section `section` ("body_controller" or "strut_controller") with values
        `given`, as this controller reads it: each ``<name>.<key>`` entry of its own (a setting or
        a ``model.*`` override) in place of ``<key>``, the entries scoped to other controllers left
        out (a new dict). A key that is itself a setting (``adaptive.force_scale``) is not scoped."""
        plain = _all_keys(section) | {s.key for s in self.settings_table(section)}
        names = set(_REGISTRY) | {self.name}

        def scope(key):  # the controller an entry is scoped to, or None
            head = key.partition(".")[0]
            return head if head in names and key not in plain else None

        given = given or {}
        own = {k: v for k, v in given.items() if scope(k) is None}
        own.update({k[len(self.name) + 1:]: v for k, v in given.items() if scope(k) == self.name})
        return own

    def resolve(self, section, given):
        """Settings of a section for this controller: given values or defaults, checked; a key that
        no registered controller knows (and not ``model.*``) raises ValueError."""
        return resolve(self.settings_table(section), given, strict=True, other_keys=_all_keys(section))

    def make_body_law(self, model, settings, period):
        """The body law object, or None if the controller has no upper level."""
        if self.body_law is None:
            return None
        return self.body_law(model, settings, period, ALL_CORNERS)

    def make_strut_law(self, model, settings, period, corners=ALL_CORNERS):
        """The strut law object for the given corners."""
        return self.strut_law(model, settings, period, tuple(corners))

    def rest_forces(self, pose, stroke, model, body_settings=None, strut_settings=None, period=None,
                    strut_model=None):
        """Ideal strut forces (4,) [N] the closed loop settles to at rest at this body pose
        (heave, roll, pitch) and these strokes (4,) [m], or None if any pose is at rest.

        For the sliding controller: F_r(pose) - a tan(pi s_c / (2 s_c,max)). `model` is the body
        law's model, `strut_model` the strut law's (default the same); `period` defaults to the
        model's control_rate_hz (1 ms if absent); it does not change the rest forces.
        """
        if period is None:
            period = 1.0 / float(model.get("control_rate_hz", 1000.0))
        requested = None
        if self.body_law is not None:
            requested = body_rest_request(self.make_body_law(model, body_settings or {}, period), pose, stroke)
        strut = self.make_strut_law(model if strut_model is None else strut_model, strut_settings or {}, period)
        return strut.rest_force(requested, np.asarray(stroke, dtype=float))


def body_rest_request(law, pose, stroke):
    """A body law's `rest_request` at pose (3,), with the strokes (4,) [m] if it `uses_strokes`."""
    return law.rest_request(pose, stroke) if getattr(law, "uses_strokes", False) else law.rest_request(pose)


_REGISTRY = {}


def _all_keys(section):
    return {s.key for spec in _REGISTRY.values() for s in spec.settings_table(section)}


def register(spec, replace=False):
    """Add a controller under `spec.name`. Refuses a taken name (unless `replace`) and a setting
    key that another controller already uses with a different meaning."""
    if not isinstance(spec, ControllerSpec):
        raise TypeError("register() takes a ControllerSpec")
    if spec.name in _REGISTRY and not replace:
        raise ValueError(f"controller {spec.name!r} is already registered")
    # the name scopes settings (`own_section`): `strut_controller.<name>.<key>` must read one way
    if not spec.name.isidentifier() or spec.name == MODEL_PREFIX.rstrip("."):
        raise ValueError(f"controller name {spec.name!r}: expected a Python identifier other than 'model'")
    for section in (BODY_SECTION, STRUT_SECTION):
        mine = {s.key: s for s in spec.settings_table(section)}
        for other in _REGISTRY.values():
            if other.name == spec.name:
                continue
            for s in other.settings_table(section):
                if s.key in mine and mine[s.key] != s:
                    raise ValueError(f"{section}.{s.key} of {spec.name!r} differs from the one of {other.name!r}: "
                                     "give a new meaning a new key")
        # `<name>.<key>` is the entry of setting <key> for controller <name> only: no setting may be that
        own = {n: {s.key for s in c.settings_table(section)} for n, c in {**_REGISTRY, spec.name: spec}.items()}
        for key in set().union(*own.values()):
            head, _, rest = key.partition(".")
            if rest in own.get(head, ()):
                raise ValueError(f"{section}.{key}: reads as setting {rest!r} of controller {head!r} only: "
                                 "give the setting another key")
    _REGISTRY[spec.name] = spec
    return spec


def unregister(name):
    """Remove a controller (tests, experiments); a plugin's is loaded again by `load_plugins`."""
    del _REGISTRY[name]
    for key in [key for key, spec in _PLUGINS.items() if spec.name == name]:
        del _PLUGINS[key]


#: the entry point group of controllers from other packages
PLUGIN_GROUP = "suspension_sil.controllers"
_PLUGINS = {}  # (distribution, entry point name) -> the ControllerSpec it registered


class PluginError(RuntimeError):
    """A controller plugin that cannot be used; the message (one line) names its distribution and
    entry point."""


def load_plugins():
    """Register the controller of every entry point in `PLUGIN_GROUP` of the installed
    distributions (each object a `ControllerSpec`); one already loaded is skipped, so every
    command and node process calls this at start. Raises PluginError for the first that fails to
    load, is no ControllerSpec or clashes with a registered controller."""
    for ep in entry_points(group=PLUGIN_GROUP):
        dist = ep.dist.name if ep.dist is not None else "an unknown distribution"
        key = (dist, ep.name)
        if key in _PLUGINS:
            continue
        where = f"controller plugin {ep.name!r} of {dist} (entry point {ep.name} = {ep.value} in {PLUGIN_GROUP})"
        try:
            spec = ep.load()
            if not isinstance(spec, ControllerSpec):
                raise TypeError(f"its object is a {type(spec).__name__}, not a ControllerSpec")
            if _REGISTRY.get(spec.name) is not spec:  # the same distribution found twice on the path
                register(spec)
        except Exception as exc:  # noqa: BLE001 - whatever the plugin's import raises, said in one line
            raise PluginError(" ".join(f"{where}: {type(exc).__name__}: {exc}".split())) from exc
        _PLUGINS[key] = spec


def get(name):
    """The ControllerSpec registered under `name`; KeyError listing the known names."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown controller {name!r}; known: {', '.join(names())}") from None


def names():
    """Registered controller names, in registration order."""
    return tuple(_REGISTRY)


def settings_table():
    """Every setting of every registered controller, one row per (section, key): (the `Param`
    with its section set, the names of the controllers that have it), in registration order."""
    rows = {}
    for spec in _REGISTRY.values():
        for section in (BODY_SECTION, STRUT_SECTION):
            for s in spec.settings_table(section):
                rows.setdefault((section, s.key), (replace(s, section=section), []))[1].append(spec.name)
    return [(param, tuple(controllers)) for param, controllers in rows.values()]


def _register_builtins():
    register(ControllerSpec(
        "sliding", "the paper's two-level law: synergetic body law (eq. 19-23) + sliding strut law "
        "with the stroke barrier (eq. 16-18)", SynergeticBodyLaw, SlidingStrutLaw))
    register(ControllerSpec(
        "adaptive", "[reconstructed] synergetic body law + adaptive strut law estimating the actuator's gain "
        "and offset from the load cell", SynergeticBodyLaw, AdaptiveStrutLaw))
    register(ControllerSpec(
        "skyhook", "baseline: a passive spring and damper at each corner (body heave 1.3 Hz, damping ratio 0.3) "
        "plus a modal skyhook damper (0.4), both through the sliding strut law as force tracker", SkyhookBodyLaw,
        SkyhookStrutLaw))
    register(ControllerSpec(
        "passive", "valve closed, u = 0 (the paper's passive system)", None, PassiveStrutLaw))


_register_builtins()
