"""Loading and validating the configuration: a preset, then params files, then ``--set`` overlays.

Files are ROS 2 parameter YAML (see `schema`), so the ROS nodes read the very same files. Every
problem is refused with one `ConfigError` naming the source (file or ``--set``) and the key; a
physically odd but usable configuration (precharge above static pressure) loads with a
`ConfigWarning`.
"""

import difflib
import re
import stat
import warnings
from collections.abc import Hashable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from suspension_plant import equilibrium, model, parameters
from suspension_plant.corners import CORNERS

from . import schema
from .schema import SHARED

#: the presets, package data (in a source checkout a link to the repository's config/)
PRESET_DIR = Path(__file__).resolve().parent / "presets"

#: the largest parameter file read: the presets are under 10 KB, and PyYAML (pure Python) reads
#: dense YAML at some 50 KB/s on a loaded 2-core machine, so a larger file would stall a command
MAX_FILE_BYTES = 256 * 1024
#: the deepest nesting of mappings and lists in a parameter file (a full set nests 7, its values included)
MAX_DEPTH = 32


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the source and the key."""


class ConfigWarning(UserWarning):
    """A configuration that loads but deserves a look (e.g. precharge above static pressure)."""


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads floats as YAML 1.2 and ROS 2 do, and refuses duplicate keys, aliases
    and nesting deeper than MAX_DEPTH.

    YAML 1.1 (PyYAML) needs a dot and a signed exponent, so ``1e-3`` and ``4.5e6`` would load as
    strings while ROS 2 reads them as doubles. A duplicate key would silently drop a value.
    """

    yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:float"]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    _depth = 0  # of the node being composed

    def compose_node(self, parent, index):
        # ROS 2's parameter parser refuses aliases too ("Will not support aliasing"); refusing them
        # also keeps a file of nested aliases (a "billion laughs") from expanding in a message
        if self.check_event(yaml.AliasEvent):
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed (nor in ROS 2)",
                                              self.peek_event().start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels",
                                                  self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, Hashable):  # a list or mapping as a key: SafeLoader refuses it
                continue
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark,
                    f"found duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


# registered after the int resolver, so plain integers stay integers
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
                    |[-+]?[0-9]+[eE][-+]?[0-9]+
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


class _Dumper(yaml.SafeDumper):
    """Block-style mappings as in the hand-written presets, per-corner lists on one line."""


_Dumper.add_representer(
    list, lambda dumper, data: dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=True))


@dataclass
class Config:
    """A validated configuration.

    ``shared``: flat {dotted key: value} of the ``/**`` section (what `suspension_plant.parameters.pack`
    takes); ``nodes``: {node name: flat dict}; ``sources``: where the values came from, in layer
    order; ``warnings``: the messages of the warnings emitted while loading.
    """

    shared: dict
    nodes: dict
    sources: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    def section(self, name):
        """A copy of one section's flat dict: ``"/**"`` (or ``"shared"``) or a node name."""
        if name in (SHARED, "shared"):
            return dict(self.shared)
        if name in self.nodes:
            return dict(self.nodes[name])
        raise KeyError(f"unknown section {name!r}; known: {', '.join(schema.sections())}")

    def node_parameters(self, node):
        """What node ``node`` sees under ROS 2: the shared parameters plus its own section."""
        return {**self.shared, **self.section(node)}

    def __getitem__(self, name):
        """A value by qualified (``--set``) name, e.g. ``config["road_generator.power"]``."""
        section, key = schema.split_qualified(name)
        return self.section(section)[key]

    def flat(self):
        """{qualified name: value} of every parameter, for run metadata (each is a valid --set)."""
        out = {}
        for section in schema.sections():
            for key, value in self.section(section).items():
                out[schema.qualified(section, key)] = value
        return out

    def to_ros_dict(self):
        """The nested ROS 2 parameter structure {section: {"ros__parameters": {...}}}."""
        return {section: {"ros__parameters": _nest(self.section(section))}
                for section in schema.sections()}

    def to_ros_yaml(self):
        """The full parameter set as ROS 2 parameter YAML (loads back as a complete preset)."""
        header = "".join(f"# from {source}\n" for source in self.sources)
        body = yaml.dump(self.to_ros_dict(), Dumper=_Dumper, sort_keys=False)
        return header + body


def available_presets(config_dir=None):
    """Names of the presets in ``config_dir`` (default: the shipped presets)."""
    return sorted(p.stem for p in Path(config_dir or PRESET_DIR).glob("*.yaml"))


def load_config(preset="paper", params_files=(), sets=(), config_dir=None, rest_check=True):
    """Load a preset, overlay params files then ``--set`` strings, validate, and return a Config.

    ``preset``: a preset name (``paper``, ``realistic``: ``<config_dir>/<name>.yaml``) or a path to
    a complete ROS 2 parameter YAML. ``params_files``: paths of partial overlays, applied in order.
    ``sets``: ``"key=value"`` strings applied last; a key whose first component is a node section
    (``road_generator.power=0.1``) targets that node, any other the shared section
    (``vehicle.body_mass=1800``); the value is YAML (``1e-3``, ``[1, 2, 3, 4]``, ``paper``).
    A parameter with a default (a controller's setting) has it unless a layer sets it.
    Raises ConfigError on the first problem; warns (ConfigWarning) for each corner whose
    accumulator precharge exceeds its static cylinder pressure. ``rest_check=False`` skips solving
    the car's static equilibrium, and so those warnings and the refusal of a car without one: for
    a caller that never uses the rest state (a graph node that neither solves nor simulates the
    car; the solve costs it scipy.optimize and a numba kernel, about 0.3 s of CPU to start).
    """
    if isinstance(params_files, (str, Path)):
        params_files = (params_files,)
    if isinstance(sets, str):
        sets = (sets,)
    # the defaults first (controller settings): a preset need not list a controller registered later
    values = {section: {key: p.normalise(p.default) for key, p in schema.params(section).items()
                        if p.default is not None} for section in schema.sections()}
    origin = {}  # qualified name -> source of its current value
    sources = []

    def apply(layer, source):
        sources.append(source)
        for section, key, value in layer:
            values[section][key] = value
            origin[schema.qualified(section, key)] = source

    path, source = _preset_path(preset, config_dir)
    apply(_file_layer(path, source), source)
    missing = [schema.qualified(p.section, p.key) for p in schema.parameters()
               if p.required and p.key not in values[p.section]]
    if missing:
        raise ConfigError(f"{source}: a preset must set every parameter (partial files go in "
                          f"--params-file); missing {len(missing)}: {', '.join(missing)}")
    for params_file in params_files:
        source = _display(Path(params_file))
        apply(_file_layer(Path(params_file), source), source)
    for text in sets:
        # quoted when it holds a line break or a control character: a source is one line of a message
        # and of the "# from" header of a dumped set
        source = f"--set {text if text.isprintable() else repr(text)}"
        apply([_set_entry(text, source)], source)

    # table order, whatever order the files used, so dumps and metadata read the same every time
    ordered = {s: {k: values[s][k] for k in schema.params(s) if k in values[s]} for s in schema.sections()}
    config = Config(shared=ordered[SHARED],
                    nodes={s: ordered[s] for s in schema.node_sections()}, sources=sources)
    _cross_check(config, origin, sources)
    for message in _precharge_warnings(config, origin, sources) if rest_check else ():
        warnings.warn(message, ConfigWarning, stacklevel=2)
        config.warnings.append(message)
    return config


def _preset_path(preset, config_dir):
    text = str(preset)
    if isinstance(preset, Path) or "/" in text or "\\" in text or text.endswith((".yaml", ".yml")):
        return Path(preset), _display(Path(preset))
    path = Path(config_dir or PRESET_DIR) / f"{text}.yaml"
    if not path.is_file():
        known = ", ".join(available_presets(config_dir)) or "none"
        raise ConfigError(f"unknown preset {text!r}: known presets {known} "
                          f"(or give the path of a YAML file)")
    # by name, so no machine path lands in run metadata
    return path, f"preset {text}" if config_dir is None else _display(path)


def _display(path):
    # a file below the working directory by its relative name, so no machine path lands in run metadata
    try:
        return path.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(path)


def _file_layer(path, source):
    """[(section, key, value)] of one parameter file, each value validated."""
    doc = _parse(_read_text(path, source), source)
    if doc is None:
        return []
    if not isinstance(doc, dict):
        raise ConfigError(f"{source}: expected a mapping of sections "
                          f"({', '.join(schema.sections())}) to {{ros__parameters: ...}}")
    layer = []
    known = schema.sections()
    for section, body in doc.items():
        if section not in known:
            close = difflib.get_close_matches(str(section), known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{source}: unknown section {section!r} (known: {', '.join(known)}){hint}")
        if not isinstance(body, dict) or set(body) != {"ros__parameters"}:
            raise ConfigError(f"{source}: section {section!r} must be a mapping with the single "
                              f"key 'ros__parameters'")
        tree = body["ros__parameters"] or {}
        if not isinstance(tree, dict):
            raise ConfigError(f"{source}: section {section!r}: ros__parameters must be a mapping")
        for key, value in _flatten(tree, source, section):
            layer.append((section, key, _validated(section, key, value, source)))
    return layer


def _read_text(path, source):
    """The UTF-8 text of a parameter file; ConfigError unless it is a readable regular file of at
    most MAX_FILE_BYTES (a FIFO or a device would block or never end)."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        raise ConfigError(f"{source}: cannot read it: {getattr(exc, 'strerror', None) or exc}") from None
    if not stat.S_ISREG(mode):
        raise ConfigError(f"{source}: not a regular file")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read it: {exc.strerror}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ConfigError(f"{source}: larger than {MAX_FILE_BYTES // 1024} KiB, the limit of a parameter file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{source}: not UTF-8 text (byte {exc.start}); a parameter file is ROS 2 parameter "
                          "YAML") from None


def _parse(text, source, what="invalid YAML"):
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: {what}{_yaml_problem(exc)}") from None


def _yaml_problem(exc):
    mark = getattr(exc, "problem_mark", None)
    if mark is None or not getattr(exc, "problem", None):
        return ": " + " ".join(str(exc).split())  # one line: a ReaderError says where on a second one
    return f" at line {mark.line + 1}, column {mark.column + 1}: {exc.problem}"


def _flatten(tree, source, section, prefix=""):
    # ROS 2 joins nested names with dots; a dotted key written flat is the same parameter
    seen = set()
    for name, value in tree.items():
        if not isinstance(name, str):
            raise ConfigError(f"{source}: section {section!r}: key {name!r} is not a string")
        key = prefix + name
        if isinstance(value, dict):
            yield from _flatten(value, source, section, key + ".")
            continue
        if key in seen:
            raise ConfigError(f"{source}: {schema.qualified(section, key)}: set twice")
        seen.add(key)
        yield key, value


def _set_entry(text, source):
    """(section, key, value) of one ``key=value`` string."""
    name, eq, raw = text.partition("=")
    name = name.strip()
    if not eq or not name:
        raise ConfigError(f"{source}: expected key=value, e.g. vehicle.body_mass=1800")
    value = _parse(raw, source, "value is not valid YAML")
    section, key = schema.split_qualified(name)
    return section, key, _validated(section, key, value, source)


def _validated(section, key, value, source):
    param = schema.lookup(section, key)
    name = schema.qualified(section, key)
    if param is None:
        raise ConfigError(f"{source}: {name}: unknown key{_suggestion(section, key, source)}")
    try:
        return param.normalise(value)
    except ValueError as exc:
        problem = str(exc)  # it shows the value: a file's long list would fill the screen
        if len(problem) > 300:
            problem = problem[:300] + " ..."
        raise ConfigError(f"{source}: {name}: {problem}") from None


def _suggestion(section, key, source):
    on_command_line = source.startswith("--set")
    elsewhere = [p for p in schema.parameters() if p.key == key and p.section != section]
    if elsewhere and not on_command_line:
        return f"; it belongs in section {elsewhere[0].section!r}"
    if elsewhere:
        return f"; did you mean {schema.qualified(elsewhere[0].section, key)!r}?"
    if on_command_line:
        close = difflib.get_close_matches(schema.qualified(section, key),
                                          [schema.qualified(p.section, p.key) for p in schema.parameters()], n=1)
        return f"; did you mean {close[0]!r}?" if close else ""
    close = difflib.get_close_matches(key, list(schema.params(section)), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _cross_check(config, origin, sources):
    flat = config.flat()
    for check in schema.CROSS_CHECKS:
        got = [flat[name] for name in check.names]
        if check.test(*got):
            continue
        # blame the latest layer that touched one of the keys, and say where the others came from
        primary = max((origin[name] for name in check.names), key=sources.index)
        others = {}
        for name in check.names:
            if origin[name] != primary:
                others.setdefault(origin[name], []).append(name)
        where = "".join(f" ({', '.join(names)} from {src})" for src, names in others.items())
        values = ", ".join(f"{name} = {value!r}" for name, value in zip(check.names, got))
        raise ConfigError(f"{primary}: {', '.join(check.names)}: requires {check.requirement}; "
                          f"got {values}{where}")


def _precharge_warnings(config, origin, sources):
    """Messages for each corner whose precharge is above its static cylinder pressure.

    Its gas volume at rest would then exceed V_T (docs/model.md: the paper preset's corners 3 and 4).
    """
    try:
        state, _ = equilibrium.static_state(parameters.pack(config.shared))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ConfigError(f"{' + '.join(sources)}: no static equilibrium on a flat road: "
                          f"{exc}") from None
    pressures = state[model.CYL_P:model.CYL_P + len(CORNERS)]
    precharges = config.shared["accumulator.precharge"]
    source = origin["accumulator.precharge"]
    return [f"{source}: accumulator.precharge: corner {i + 1} ({CORNERS[i]}): precharge "
            f"{pre / 1e6:.4g} MPa is above the static cylinder pressure {p / 1e6:.4g} MPa, so "
            f"its gas volume at rest would exceed accumulator.volume (V_T); loaded anyway"
            for i, (pre, p) in enumerate(zip(precharges, pressures)) if pre > p]


def _nest(flat):
    tree = {}
    for key, value in flat.items():
        *parents, leaf = key.split(".")
        node = tree
        for name in parents:
            node = node.setdefault(name, {})
        node[leaf] = value
    return tree
