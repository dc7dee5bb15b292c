"""Controller settings as data, and the controller's own model of the vehicle.

Every law class lists its settings in a class attribute ``SETTINGS``: a tuple of `Setting`
(key, default, unit, range, description). The body law reads the ``body_controller`` section of
the configuration, the strut laws the ``strut_controller`` section; both are flat dicts with
dotted keys. A section may also hold ``model.<shared key>`` entries: they override the shared
vehicle configuration in the controller's own model only (`controller_model`), so that a
mismatch between controller and plant can be set and swept.
"""

import math
from dataclasses import dataclass

MODEL_PREFIX = "model."
BODY_SECTION = "body_controller"
STRUT_SECTION = "strut_controller"
SECTIONS = (BODY_SECTION, STRUT_SECTION)


@dataclass(frozen=True)
class Setting:
    """One configuration key of a law.

    key : name inside the section (flat, may be dotted); default : value used when absent;
    unit : SI unit ("-" for none); description : one line, with the paper's symbol;
    low, high : numeric bounds (None: unbounded), exclusive when low_open / high_open;
    choices : the allowed strings for a non-numeric setting.
    """

    key: str
    default: object
    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None

    @property
    def range_text(self):
        """The range written out, e.g. "(0, inf)", "[0, 1]" or "{imu, difference}"."""
        if self.choices is not None:
            return "{" + ", ".join(self.choices) + "}"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        left = "(" if self.low is None or self.low_open else "["
        right = ")" if self.high is None or self.high_open else "]"
        return f"{left}{lo}, {hi}{right}"

    def check(self, value):
        """The value converted (float or str) and checked against the range; ValueError if not."""
        if self.choices is not None:
            value = str(value)
            if value not in self.choices:
                raise ValueError(f"setting {self.key!r} = {value!r}: expected one of {self.range_text}")
            return value
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"setting {self.key!r} = {value!r}: expected a number [{self.unit}]") from None
        bad = (not math.isfinite(value)
               or (self.low is not None and (value < self.low or (self.low_open and value == self.low)))
               or (self.high is not None and (value > self.high or (self.high_open and value == self.high))))
        if bad:
            raise ValueError(f"setting {self.key!r} = {value!r} [{self.unit}] is outside {self.range_text}")
        return value


def resolve(table, given=None, strict=False, other_keys=()):
    """Values for every setting of `table` (tuple of Setting): given value or default, checked.

    With `strict`, a key of `given` that is not in `table`, not in `other_keys` and not a
    ``model.*`` override raises ValueError (a typo in the configuration).
    """
    given = {} if given is None else given
    known = {s.key for s in table}
    if strict:
        unknown = [k for k in given if k not in known and k not in other_keys and not k.startswith(MODEL_PREFIX)]
        if unknown:
            raise ValueError(f"unknown controller setting(s) {sorted(unknown)}; known: {sorted(known)}")
    return {s.key: s.check(given.get(s.key, s.default)) for s in table}


def controller_model(shared, section):
    """The controller's own model: the flat shared configuration with the section's
    ``model.<shared key>`` overrides applied (a new dict; `shared` is not changed).

    shared : {"vehicle.body_mass": 1750.5, ...} as in the ``/**`` section of the YAML;
    section : the controller's flat section, e.g. {"model.strut.piston_area": 1.3e-3, ...}.
    Raises KeyError for an override of a key the shared configuration does not have.
    """
    model = dict(shared)
    for key, value in (section or {}).items():
        if key.startswith(MODEL_PREFIX):
            target = key[len(MODEL_PREFIX):]
            if target not in shared:
                raise KeyError(f"{key!r} overrides {target!r}, which is not a shared configuration key")
            model[target] = value
    return model


def own_settings(section):
    """The law settings of a flat controller section: everything but the ``model.*`` overrides."""
    return {k: v for k, v in (section or {}).items() if not k.startswith(MODEL_PREFIX)}

