"""Hostile and careless input to `suspension-sil`, generated (Hypothesis): numbers that are nan,
inf, huge, negative or not numbers at all for the numeric options, any value for any
configuration key, any bytes as a parameter file. Whatever the input, a command exits with a
documented status, says what is wrong in one line without a traceback, writes nothing over its
inputs and returns quickly. No test here starts a ROS node: `run` is always refused before its
launcher (its --out is blocked, or its input is where it would write), and `simulate` runs a few
ticks at most.
"""

import contextlib
import hashlib
import io
import math
import time
from unittest import mock

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from suspension_config import schema
from suspension_config.loader import load_config
from suspension_sil.cli import EXIT_CODES, main

#: sized for a loaded 2-core machine: a refusal takes milliseconds, a few-tick simulate a few
#: hundred; derandomized so that CI runs the same examples every time
FUZZ = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
#: the longest a refused command may take [s] (a hang or a huge allocation takes far longer)
QUICK = 5.0
#: the realistic preset loads without warnings, so stderr holds the refusal alone
PRESET = ["--preset", "realistic"]


def invoke(argv):
    """(exit status, stdout, stderr, seconds) of `suspension-sil argv` run in this process."""
    out, err = io.StringIO(), io.StringIO()
    start = time.monotonic()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue(), time.monotonic() - start


def refusal(argv):
    """The one line a command refuses `argv` with, after checking the status is documented and
    non-zero, there is no traceback and it came quickly."""
    code, _, err, took = invoke(argv)
    assert code in EXIT_CODES and code != 0, (code, err)
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("warning: ")]
    assert len(lines) == 1, err
    assert took < QUICK, f"{took:.1f} s for {argv}"
    return code, lines[0]


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def blocked(tmp_path):
    """An --out that cannot be a folder (a file is in the way): `run` is refused just before its
    launcher would start the nodes, after every other check."""
    path = tmp_path / "in_the_way"
    path.write_text("not a folder\n")
    return path


# ---------------------------------------------------------------- numbers as the user types them

def _float_texts():
    finite = st.floats(allow_nan=False, allow_infinity=False)
    return st.one_of(
        finite.map(repr), finite.map(lambda x: f"{x:g}"), finite.map(lambda x: f"{x:.3e}"),
        st.integers(min_value=-10 ** 30, max_value=10 ** 30).map(str),
        st.sampled_from(["nan", "-nan", "inf", "-inf", "Infinity", "1e309", "-1e309", "1e-400", "0", "-0", "",
                         " ", "abc", "0x10", "1_000", "1,5", "1.5.2", "١٢", "½", "None", "true", "[1]", "1e9",
                         "9" * 50, "0.5", "0.501", "0.5009", "1000", "1000.0004", "1000.001", "233", "232",
                         "-1", "2e6", "1e6", "9223372036854775807", "9223372036854775808"]),
        st.text(max_size=12))


def _as_number(text, kind):
    """Python's reading of `text` as `kind` (float or int), or None: the reference the options
    are checked against (the documented ranges are stated in each test)."""
    try:
        value = kind(text)
    except ValueError:
        return None
    return value if kind is int or math.isfinite(value) else None


@FUZZ
@given(text=_float_texts())
@example(text="1e9")
@example(text="inf")
@example(text="0.2")
def test_duration_is_finite_at_least_the_warmup_plus_a_tick_and_at_most_a_million_ticks(blocked, text):
    code, line = refusal(["run", *PRESET, f"--duration={text}", "--out", str(blocked)])
    d = _as_number(text, float)
    # the realistic preset: metrics.warmup 0.5 s, control_rate_hz 1000: 0.501 s to 1000 s
    if d is not None and 0.501 <= d <= 1000.0:
        assert "--out" in line and "in the way" in line, line  # every check passed
    elif d is None or d < 0.501 or d > 1000.001:
        assert code == 2 and "--duration" in line, line


@FUZZ
@given(text=_float_texts())
@example(text="1e300")
@example(text="-1")
def test_power_is_finite_non_negative_and_at_most_a_million_watts_and_refused_by_its_own_name(blocked, text):
    code, line = refusal(["run", *PRESET, "--duration", "1", f"--power={text}", "--out", str(blocked)])
    p = _as_number(text, float)
    if p is not None and 0.0 <= p <= 1e6:
        assert "--out" in line, line
    else:
        assert code == 2 and "--power" in line and "--set" not in line, line


@FUZZ
@given(text=_float_texts())
def test_seed_is_an_integer_numpy_and_ros_take(blocked, text):
    code, line = refusal(["run", *PRESET, "--duration", "1", f"--seed={text}", "--out", str(blocked)])
    s = _as_number(text.strip(), int) if text.strip() else None
    if s is not None and 0 <= s < 2 ** 63:  # numpy takes any s >= 0, a ROS 2 integer parameter int64
        assert "--out" in line, line
    else:
        assert code == 2 and "--seed" in line and "--set" not in line, line


@FUZZ
@given(text=_float_texts(), command=st.sampled_from(["run", "replay", "swap"]))
@example(text="500", command="run")
@example(text="233", command="swap")
def test_domain_id_is_refused_outside_the_dds_port_range_before_anything_starts(tmp_path, text, command):
    args = {"run": ["run", *PRESET, "--duration", "1", "--out", str(tmp_path / "o")],
            "replay": ["replay", str(tmp_path / "no.mcap")], "swap": ["swap", "--to", "adaptive"]}[command]
    d = _as_number(text.strip(), int) if text.strip() else None
    if d is not None and 0 <= d <= 232:
        return  # a valid domain: the command would go on and start or look for nodes
    code, line = refusal([*args, f"--domain-id={text}"])
    assert code == 2 and "--domain-id" in line and "65536" in line, line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args", [["swap", "--to", "adaptive"], ["standby", "start", "adaptive"]])
def test_a_domain_id_in_the_environment_is_checked_naming_the_variable(monkeypatch, args):
    monkeypatch.setenv("ROS_DOMAIN_ID", "abc")
    code, line = refusal(args)
    assert code == 2 and line.startswith(f"suspension-sil {args[0]}: ") and "ROS_DOMAIN_ID=abc" in line \
        and "0..232" in line, line


# ---------------------------------------------------------------- every other numeric option

NUMERIC_OPTIONS = [  # (command line before the option, option, what it accepts)
    (["replay", "no.mcap"], "--rate", "> 0"), (["replay", "no.mcap"], "--start-offset", ">= 0"),
    (["replay", "no.mcap"], "--duration", "> 0"), (["replay", "no.mcap"], "--clock", ">= 0"),
    (["replay", "no.mcap"], "--lookahead", ">= 0"), (["replay", "no.mcap"], "--match-timeout", "> 0"),
    (["replay", "no.mcap"], "--max-rate", ">= 0"), (["regress", "no.mcap"], "--tolerance", ">= 0"),
    (["swap", "--to", "adaptive"], "--timeout", "> 0"), (["run", *PRESET], "--timeout", "> 0"),
    (["sweep", *PRESET], "--fixed-power", ">= 0"), (["sweep", *PRESET], "--duration", "> 0"),
]


@FUZZ
@given(case=st.sampled_from(NUMERIC_OPTIONS),
       text=st.sampled_from(["nan", "inf", "-inf", "1e309", "abc", "", "-1", "-1e-300", "0x1p3"]))
def test_every_numeric_option_refuses_what_is_not_a_finite_number_in_its_range(case, text):
    before, name, accepted = case
    value = _as_number(text, float)
    if value is not None and (value > 0 or (value == 0 and accepted == ">= 0")):
        return
    code, line = refusal([*before, f"{name}={text}"])  # refused as the options are parsed: nothing ran
    assert code == 2 and f"argument {name}" in line, line


@pytest.mark.parametrize("argv, message", [
    (["sweep", "--seeds", "0"], "--seeds: must be in [1, 1000]"),
    (["sweep", "--seeds", "10000000000000000000"], "--seeds"),
    (["sweep", "--power-range", "1e-4", "1", "1e18"], "N must be a whole number of points, 1 to 1000"),
    (["sweep", "--power-range", "1e-4", "1", "2.5"], "N must be a whole number"),
    (["sweep", *PRESET, "--power-range", "1e-4", "1e300", "3"], "road_generator.power: must be in [0, 1e+06]"),
    (["sweep", *PRESET, "--axis", "dead_zone", "--values", "5"], "dead_zone = 5"),
    (["sweep", *PRESET, "--seeds", "1000", "--duration", "10"], "at most 1 s for each of 1000 seeds"),
    (["sweep", "--controllers", "nope"], "invalid choice: 'nope'"),
    (["sweep", "--values", "nan"], "--values: expected a finite number"),
])
def test_sweep_options_are_checked_before_the_first_run(tmp_path, argv, message):
    code, line = refusal([*argv, "--out", str(tmp_path / "o")])
    assert code == 2 and message in line, line
    assert not (tmp_path / "o" / "sweep.csv").exists()


# ---------------------------------------------------------------- any value for any key

def _yaml_values():
    scalar = st.one_of(st.floats(), st.integers(min_value=-2 ** 70, max_value=2 ** 70), st.booleans(), st.none(),
                       st.text(max_size=8),
                       st.sampled_from([1e300, -1e300, 1e-300, 5e-324, 0.0, -0.0, 1.0, 0.5, 2.0, 1e6, 1e9, 1000.5]))
    values = st.one_of(scalar, st.lists(scalar, min_size=0, max_size=6), st.lists(st.floats(), min_size=4, max_size=4),
                       st.dictionaries(st.text(max_size=4), scalar, max_size=2))
    return st.one_of(values.map(lambda v: yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...")
                                .strip()), st.text(max_size=20))


KEYS = sorted(schema.qualified(p.section, p.key) for p in schema.parameters())
REALISTIC = load_config("realistic").flat()


@st.composite
def _key_and_value(draw):
    """A schema key and either any value or the preset's own scaled far up or down (physics
    within the schema's ranges but far from a car)."""
    key = draw(st.sampled_from(KEYS))
    own = REALISTIC.get(key)
    if isinstance(own, (float, list)) and draw(st.booleans()):
        factor = draw(st.sampled_from([1e-300, 1e-9, 1e-3, 0.5, 2.0, 1e3, 1e9, 1e300]))
        scaled = [x * factor for x in own] if isinstance(own, list) else own * factor
        return key, yaml.safe_dump(scaled, default_flow_style=True).strip().removesuffix("...").strip()
    return key, draw(_yaml_values())


@FUZZ
@given(key_value=_key_and_value(), command=st.sampled_from(["simulate", "stability"]))
@example(key_value=("control_rate_hz", "1000.5"), command="simulate")
@example(key_value=("road_generator.power", "1e300"), command="simulate")
@example(key_value=("road_generator.gain", "1e300"), command="simulate")
@example(key_value=("orifice.area", "1e300"), command="simulate")
@example(key_value=("strut.piston_area", "1e-300"), command="simulate")
@example(key_value=("strut.arm_l1", "1e-300"), command="simulate")
@example(key_value=("body_controller.model.control_rate_hz", "1"), command="simulate")
@example(key_value=("strut.arm_l1", "1e300"), command="stability")
@example(key_value=("vehicle.body_mass", "1e-9"), command="stability")
@example(key_value=("strut.bulk_modulus", "2e39"), command="simulate")
@example(key_value=("accumulator.precharge", "[4.5e-294, 4.5e-294, 4.5e-294, 4.5e-294]"), command="simulate")
@example(key_value=("strut.arm_l2", "2e8"), command="stability")
def test_any_value_for_any_key_runs_or_is_refused_in_one_line(tmp_path, key_value, command):
    """simulate, a couple of ticks (the warm-up set to 0), the figure not drawn: the numbers go
    through the loader, the controllers' checks, the equilibrium, the road and the plant; or the
    eigenvalues of stability. Never exit 1: no arithmetic error gets past the ranges."""
    key, value = key_value
    argv = {"simulate": ["simulate", "--set", "metrics.warmup=0", "--duration", "0.002", "--out", str(tmp_path / "o"),
                         "--force"],  # every example writes into the same folder
            "stability": ["stability"]}[command] + [*PRESET, "--set", f"{key}={value}"]
    with mock.patch("suspension_sil.commands.simulate.run_figure"):
        code, out, err, took = invoke(argv)
    assert code in (0, 2, 3) and "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("warning: ")]
    assert len(lines) == (0 if code == 0 else 1), err
    assert took < 3 * QUICK, f"{took:.1f} s"
    if code == 2:
        assert key in lines[0] or "--duration" in lines[0], lines[0]


@pytest.mark.parametrize("command, key, value", [
    # each took the model's arithmetic beyond floating point (ZeroDivisionError, OverflowError, or
    # for the slow ISO 8608 road a block of 5e13 samples: MemoryError), exit 3 as "impossible physics"
    ("simulate", "strut.piston_area", "1.256e-303"), ("simulate", "accumulator.volume", "2e-304"),
    ("simulate", "accumulator.precharge", "[3.6e-294, 2.8e-294, 2e-294, 2.7e-294]"),
    ("simulate", "orifice.transition_pressure", "1e-294"), ("simulate", "road_generator.gain", "5e295"),
    ("simulate", "strut.bulk_modulus", "2e39"), ("stability", "strut.arm_l1", "2e-301"),
    ("stability", "strut.arm_l2", "2e8"), ("iso8608", "road_generator.speed", "2e-8"),
    ("iso8608", "road_generator.speed", "0.02"),  # 9 GB and a minute for a 2 ms run
])
def test_values_beyond_the_floating_point_of_the_model_are_bad_input_naming_the_key(tmp_path, command, key, value):
    argv = {"simulate": ["simulate", "--duration", "0.002", "--set", "metrics.warmup=0", "--out", str(tmp_path)],
            "iso8608": ["simulate", "--road", "iso8608", "--duration", "0.002", "--set", "metrics.warmup=0",
                        "--out", str(tmp_path)],
            "stability": ["stability"]}[command]
    code, line = refusal([*argv, *PRESET, "--set", f"{key}={value}"])
    assert code == 2 and f"--set {key}={value}: " in line, line
    assert key in line.split(": ", 2)[2] and ("must be in" in line or "requires" in line), line
    assert list(tmp_path.iterdir()) == []


def test_an_arithmetic_error_the_ranges_let_through_is_a_failed_run_not_physics(tmp_path):
    def diverging(*args, **kwargs):
        return 1.0 / 0.0

    with mock.patch("suspension_sil.commands.simulate.run", diverging):
        code, line = refusal(["simulate", *PRESET, "--duration", "1", "--out", str(tmp_path)])
    assert code == 1 and line.startswith("suspension-sil simulate: the run failed: ZeroDivisionError (float division "
                                         "by zero) in test_cli_fuzz.py diverging"), line
    assert "please report it" in line


# ---------------------------------------------------------------- any bytes as a parameter file

def _documents():
    """Parameter documents near the real thing (sections, ros__parameters, schema keys) and far from it."""
    names = st.sampled_from([*schema.sections(), "ros__parameters", "/**", "x", ""])
    keys = st.sampled_from([p.key for p in schema.parameters()] + ["model", "vehicle", "nope"])
    leaf = st.one_of(st.floats(), st.integers(), st.text(max_size=6), st.lists(st.floats(), max_size=5), st.none())
    section = st.dictionaries(keys, leaf, max_size=4).map(lambda body: {"ros__parameters": body})
    near = st.dictionaries(names, st.one_of(section, leaf), max_size=3)
    tree = st.recursive(leaf, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                      st.dictionaries(st.text(max_size=4), inner, max_size=3)),
                        max_leaves=12)
    return st.one_of(near, tree).map(lambda doc: yaml.safe_dump(doc).encode())


BOMBS = {
    "aliases": b"a: &a [x, x, x, x, x, x, x, x, x]\n" + b"".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]\n".encode() for i in range(8)),
    "nesting": b"/**:\n  ros__parameters:\n    x: " + b"[" * 5000 + b"]" * 5000 + b"\n",
    "nested mappings": b"".join(b" " * i + b"k:\n" for i in range(500)),
    "binary": bytes(range(256)) * 4,
    "utf-16": "/**:\n  ros__parameters:\n    control_rate_hz: 1000.0\n".encode("utf-16"),
    "large": b"/**:\n  ros__parameters:\n    x: [" + b"1.0, " * 100_000 + b"1.0]\n",
}


@FUZZ
@given(content=st.one_of(st.binary(max_size=300), _documents(), st.sampled_from(list(BOMBS.values()))),
       command=st.sampled_from(["run", "simulate"]))
def test_any_bytes_as_a_params_file_are_read_or_refused_and_never_overwritten(tmp_path, content, command):
    """The params file sits in the output folder under the name of a file the command writes:
    loaded or not, it must come out untouched, and `run` never gets to its launcher."""
    out = tmp_path / "o"
    out.mkdir(exist_ok=True)
    params = out / ("params.yaml" if command == "run" else "result.json")
    params.write_bytes(content)
    before = digest(params)
    code, line = refusal([command, *PRESET, "--duration", "1", "--params-file", str(params), "--out", str(out)])
    assert code == 2, line
    assert digest(params) == before
    assert not (out / "logs").exists() and not (out / "simulate.png").exists()


@pytest.mark.parametrize("name", sorted(BOMBS))
def test_hostile_params_files_are_refused_quickly_naming_the_file(tmp_path, name):
    path = tmp_path / "bomb.yaml"
    path.write_bytes(BOMBS[name])
    code, line = refusal(["stability", *PRESET, "--params-file", str(path)])
    assert code == 2 and str(path) in line, line
    assert {"aliases": "aliases (*name) are not allowed", "nesting": "nested deeper than 32 levels",
            "nested mappings": "nested deeper than 32 levels", "binary": "not UTF-8 text",
            "utf-16": "not UTF-8 text", "large": "larger than 256 KiB"}[name] in line, line


def test_a_params_file_that_is_not_a_regular_file_is_refused_without_reading_it(tmp_path):
    code, line = refusal(["stability", *PRESET, "--params-file", "/dev/zero"])
    assert code == 2 and "/dev/zero: not a regular file" in line, line


# ---------------------------------------------------------------- output folders and the disk

def test_an_output_folder_where_a_file_is_in_the_way_is_refused_before_any_node(tmp_path, blocked):
    for out, problem in ((blocked, "a file is in the way of the folder"), (blocked / "sub", "a part of it is a file")):
        code, line = refusal(["run", *PRESET, "--duration", "1", "--out", str(out)])
        assert code == 2 and line == f"suspension-sil run: --out {out}: cannot write there: {problem}", line


def test_a_full_disk_is_named_as_such(tmp_path):
    """A folder on a full disk is refused before any work; a write that fails later is named by
    its file (test_outputs.py); here /dev/full, which refuses every write with ENOSPC, stands for
    the folder's probe."""
    with mock.patch("suspension_sil.cli.tempfile.TemporaryFile", lambda dir: open("/dev/full", "wb")):
        code, line = refusal(["simulate", *PRESET, "--duration", "1", "--out", str(tmp_path / "o")])
    assert code == 2 and line == f"suspension-sil simulate: --out {tmp_path / 'o'}: cannot write there: disk full", line


def test_the_exit_codes_are_one_table_shown_by_help():
    assert set(EXIT_CODES) == {0, 1, 2, 3, 130}
    code, out, _, _ = invoke(["--help"])
    assert code == 0
    for status, meaning in EXIT_CODES.items():
        assert f"{status:>3}  {meaning.split(':')[0]}" in out, out
