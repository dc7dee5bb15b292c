"""Comfort metrics (docs/model.md eq. 30) on synthetic traces with closed-form answers."""

import json
import math

import numpy as np
import pytest

from metrics.comfort import METRIC_DOCS, SCORE_DOCS, Trace, compute_metrics, head, ja, jc, metric_table_markdown, rms
from metrics.iso2631 import wk_rms

DT = 1e-3
WARMUP = 0.5
# 0.5 s warm-up + 10 s window: the window holds whole periods of every test frequency below, so
# the sampled RMS of a sine equals A / sqrt(2) to rounding.
N = int(round(10.5 / DT))
T = np.arange(N) * DT
W = 2.0 * math.pi * 2.0  # 2 Hz


def make_trace(heave=None, roll=None, pitch=None, stroke=None, tyre=None, pressure=None, flow=None, **counters):
    zeros, zeros4 = np.zeros(N), np.zeros((N, 4))
    return Trace(dt=DT,
                 heave_acc=zeros if heave is None else heave,
                 roll_acc=zeros if roll is None else roll,
                 pitch_acc=zeros if pitch is None else pitch,
                 stroke=zeros4 if stroke is None else stroke,
                 tyre_force=zeros4 if tyre is None else tyre,
                 cylinder_pressure=zeros4 if pressure is None else pressure,
                 valve_flow=zeros4 if flow is None else flow,
                 **counters)


def test_rms_of_a_sine_is_amplitude_over_sqrt2():
    assert rms(3.0 * np.sin(W * T), DT, WARMUP) == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-12)


def test_jc_is_the_ratio_of_sine_amplitudes():
    active = make_trace(heave=0.7 * np.sin(W * T))
    passive = make_trace(heave=2.0 * np.cos(2.0 * W * T))
    assert jc(active, passive, WARMUP) == pytest.approx(0.35, rel=1e-12)


def test_ja_uses_the_magnitude_of_roll_and_pitch():
    # Active: theta'' = A sin, phi'' = A cos, so a'' = A exactly and RMS(a'') = A.
    # Passive: pure roll B sin, RMS B / sqrt(2). Ja = A sqrt(2) / B.
    a, b = 0.3, 1.2
    active = make_trace(roll=a * np.sin(W * T), pitch=a * np.cos(W * T))
    passive = make_trace(roll=b * np.sin(W * T))
    assert ja(active, passive, WARMUP) == pytest.approx(a * math.sqrt(2.0) / b, rel=1e-12)


def test_spike_inside_warmup_is_ignored_and_outside_is_not():
    heave = np.sin(W * T)
    passive = make_trace(heave=np.sin(W * T))
    spiked_early = heave.copy()
    spiked_early[int(0.2 / DT)] = 1e3
    spiked_early[int(WARMUP / DT) - 1] = 1e3  # the last sample before the window
    assert jc(make_trace(heave=spiked_early), passive, WARMUP) == pytest.approx(1.0, rel=1e-12)
    # The same trace counted from t = 0 sees the spikes; so does a spike at the window's first sample.
    assert jc(make_trace(heave=spiked_early), passive, 0.0) > 5.0
    spiked_late = heave.copy()
    spiked_late[int(WARMUP / DT)] = 1e3
    assert jc(make_trace(heave=spiked_late), passive, WARMUP) > 5.0


def test_zero_passive_rms_is_a_clear_error():
    active = make_trace(heave=np.sin(W * T), roll=np.sin(W * T))
    with pytest.raises(ValueError, match="passive reference has zero RMS heave"):
        jc(active, make_trace(), WARMUP)
    with pytest.raises(ValueError, match="passive reference has zero RMS angular"):
        ja(active, make_trace(heave=np.sin(W * T)), WARMUP)
    with pytest.raises(ValueError, match="passive reference"):
        compute_metrics(active, make_trace(), 0.04, np.ones(4), WARMUP)


def test_mismatched_runs_and_bad_windows_are_refused():
    active = make_trace(heave=np.sin(W * T))
    short = Trace(dt=DT, heave_acc=np.ones(10), roll_acc=np.ones(10), pitch_acc=np.ones(10),
                  stroke=np.zeros((10, 4)), tyre_force=np.zeros((10, 4)),
                  cylinder_pressure=np.zeros((10, 4)), valve_flow=np.zeros((10, 4)))
    with pytest.raises(ValueError, match="length"):
        jc(active, short)
    with pytest.raises(ValueError, match="no samples"):
        jc(active, active, warmup=11.0)
    with pytest.raises(ValueError, match="shape"):
        make_trace(stroke=np.zeros((N, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        make_trace(heave=np.full(N, np.nan))


def corner_trace():
    """Active run with hand-computable tyre, stroke and power traces; passive with a plain sine."""
    static = np.array([5724.0, 4000.0, 3066.5, 4400.0])
    dyn_amp = np.array([500.0, 250.0, 0.0, 0.0])
    tyre = static + np.outer(np.sin(W * T), dyn_amp)
    tyre[:, 2] = static[2] + 120.0          # constant offset: RMS = max = 120
    tyre[:, 3] = static[3]
    tyre[int(3.0 / DT):int(3.1 / DT), 3] = 0.0   # 0.1 s lift-off: max = static, RMS = static sqrt(0.1/10)

    stroke_max = 0.04
    stroke = np.zeros((N, 4))
    stroke[:, 0] = 0.03 * np.sin(W * T)     # 2 Hz at 1 kHz: samples hit the peak: max 0.75, RMS 0.75/sqrt(2)
    stroke[:, 1] = -0.01                    # sign must not matter: 0.25, 0.25
    stroke[:, 2] = 0.044                    # beyond the limit (bump stop): 1.1, 1.1

    p, u, p3, u3 = 3e6, 2e-5, 4e6, 1e-5
    pressure = np.zeros((N, 4))
    flow = np.zeros((N, 4))
    pressure[:, 0], flow[:, 0] = p, u                   # +p u
    pressure[:, 1], flow[:, 1] = p, -u / 2.0            # -p u / 2 (energy back to the return line)
    pressure[:, 2], flow[:, 2] = p3, u3 * np.sin(W * T)  # mean 0, mean |.| = (2/pi) p3 u3

    active = make_trace(heave=0.5 * np.sin(W * T), roll=0.2 * np.sin(W * T), pitch=0.2 * np.cos(W * T),
                        stroke=stroke, tyre=tyre, pressure=pressure, flow=flow,
                        liftoff_time_s=[0.0, 0.0, 0.0, 0.1], bump_stop_time_s=[0.0, 0.0, 10.5, 0.0],
                        valve_saturated_ticks=[3, 0, 0, 7], cavitation_time_s=[0.25, 0.0, 0.0, 0.0])
    passive = make_trace(heave=np.sin(W * T), roll=0.4 * np.sin(W * T))
    hand = {
        "rms_dyn_tyre_load_N": [500.0 / math.sqrt(2.0), 250.0 / math.sqrt(2.0), 120.0, static[3] * math.sqrt(0.01)],
        "max_dyn_tyre_load_N": [500.0, 250.0, 120.0, static[3]],
        "stroke_usage_rms": [0.75 / math.sqrt(2.0), 0.25, 1.1, 0.0],
        "stroke_usage_max": [0.75, 0.25, 1.1, 0.0],
        "mean_hydraulic_power_W": p * u / 2.0,
        "mean_abs_hydraulic_power_W": 1.5 * p * u + 2.0 / math.pi * p3 * u3,
    }
    return active, passive, stroke_max, static, hand


def test_tyre_load_stroke_usage_and_power_match_hand_computation():
    active, passive, stroke_max, static, hand = corner_trace()
    m = compute_metrics(active, passive, stroke_max, static, WARMUP)["metrics"]
    for key in ("rms_dyn_tyre_load_N", "max_dyn_tyre_load_N", "stroke_usage_rms", "stroke_usage_max"):
        assert m[key] == pytest.approx(hand[key], rel=1e-9, abs=1e-9), key
    assert m["mean_hydraulic_power_W"] == pytest.approx(hand["mean_hydraulic_power_W"], rel=1e-9)
    # Discrete mean of |sin| over 1000 samples a period differs from 2/pi by O(1e-6).
    assert m["mean_abs_hydraulic_power_W"] == pytest.approx(hand["mean_abs_hydraulic_power_W"], rel=1e-5)


def test_scores_accelerations_and_counters_in_the_full_result():
    active, passive, stroke_max, static, _ = corner_trace()
    out = compute_metrics(active, passive, stroke_max, static, WARMUP)
    m = out["metrics"]
    assert out["Jc"] == pytest.approx(0.5, rel=1e-12)
    assert out["Ja"] == pytest.approx(0.2 / (0.4 / math.sqrt(2.0)), rel=1e-12)
    assert out["Wk"] == pytest.approx(0.5, rel=1e-9)  # the passive heave is twice the active one: so is its Wk
    assert m["rms_body_acc_m_s2"] == pytest.approx(0.5 / math.sqrt(2.0), rel=1e-12)
    assert m["rms_angular_acc_rad_s2"] == pytest.approx(0.2, rel=1e-12)
    assert m["rms_roll_acc_rad_s2"] == pytest.approx(0.2 / math.sqrt(2.0), rel=1e-12)
    assert m["rms_pitch_acc_rad_s2"] == pytest.approx(0.2 / math.sqrt(2.0), rel=1e-12)
    assert m["passive_rms_body_acc_m_s2"] == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-12)
    assert m["passive_rms_angular_acc_rad_s2"] == pytest.approx(0.4 / math.sqrt(2.0), rel=1e-12)
    # The weighted RMS filters the whole trace and leaves out the warm-up, like wk_rms with a skip.
    assert m["wk_rms_m_s2"] == pytest.approx(wk_rms(active.heave_acc, 1.0 / DT, skip_s=WARMUP), rel=1e-12)
    assert m["passive_wk_rms_m_s2"] == pytest.approx(2.0 * m["wk_rms_m_s2"], rel=1e-9)
    assert m["liftoff_time_s"] == [0.0, 0.0, 0.0, 0.1]
    assert m["bump_stop_time_s"] == [0.0, 0.0, 10.5, 0.0]
    assert m["valve_saturated_ticks"] == [3, 0, 0, 7]
    assert m["cavitation_time_s"] == [0.25, 0.0, 0.0, 0.0]
    assert m["duration_s"] == pytest.approx(10.5)
    assert m["warmup_s"] == WARMUP


def test_schema_is_exact_documented_and_json_plain():
    active, passive, stroke_max, static, _ = corner_trace()
    out = compute_metrics(active, passive, stroke_max, static, WARMUP)
    assert set(out) == {"Jc", "Ja", "Wk", "window_s", "reference_fault", "metrics"} == set(SCORE_DOCS) | {"metrics"}
    assert out["window_s"] == [WARMUP, pytest.approx(10.5)] and out["reference_fault"] is None
    assert list(out["metrics"]) == list(METRIC_DOCS)
    for key, value in out["metrics"].items():
        if isinstance(value, list):
            assert len(value) == 4 and all(type(v) in (float, int) for v in value), key
        else:
            assert type(value) is float, key
    assert type(out["Jc"]) is float and type(out["Ja"]) is float
    assert json.loads(json.dumps(out)) == out
    table = metric_table_markdown()
    assert all(f"`{key}`" in table for key in METRIC_DOCS)


def test_a_passive_twin_cut_short_by_its_fault_is_compared_where_both_are_valid():
    m = int(round(5.5 / DT))  # the twin's last valid sample is the one before t = 5.5 s: a 5 s window of whole periods
    # after the twin's fault the active car rides ten times rougher: none of that may reach Jc, Ja
    active = make_trace(heave=np.where(T < 5.5, 0.5, 5.0) * np.sin(W * T), roll=np.where(T < 5.5, 0.2, 2.0) * np.sin(W * T))
    whole = make_trace(heave=np.sin(W * T), roll=0.4 * np.sin(W * T))
    fault = {"message": "corner 1: state wheel_z is not finite at t = 5.5010 s", "t": (m + 1) * DT}
    out = compute_metrics(active, head(whole, m), 0.04, np.zeros(4), WARMUP, fault)
    assert out["Jc"] == pytest.approx(0.5, rel=1e-12) and out["Ja"] == pytest.approx(0.5, rel=1e-12)
    assert out["window_s"] == [WARMUP, fault["t"]] and out["reference_fault"] == fault
    assert out["metrics"]["passive_rms_body_acc_m_s2"] == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-12)
    assert out["metrics"]["passive_wk_rms_m_s2"] == pytest.approx(wk_rms(whole.heave_acc[:m], 1.0 / DT, skip_s=WARMUP))
    # the active car's own metrics stay over its whole run, as without the fault
    assert out["metrics"] == {**compute_metrics(active, whole, 0.04, np.zeros(4), WARMUP)["metrics"],
                              **{k: v for k, v in out["metrics"].items() if k.startswith("passive_")}}
    assert out["metrics"]["rms_body_acc_m_s2"] == pytest.approx(math.sqrt((0.25 * 5.0 + 25.0 * 5.0) / 10.0) / math.sqrt(2.0))
    # a fault within the warm-up leaves no window: null scores, plain JSON (no NaN)
    early = {"message": "body: state heave is not finite at t = 0.3000 s", "t": 0.3}
    out = compute_metrics(active, head(whole, 299), 0.04, np.zeros(4), WARMUP, early)
    assert out["Jc"] is None and out["Ja"] is None and out["window_s"] is None and out["reference_fault"] == early
    assert [out["metrics"][k] for k in METRIC_DOCS if k.startswith("passive_")] == [None, None, None]
    assert json.loads(json.dumps(out, allow_nan=False)) == out
    assert compute_metrics(active, None, 0.04, np.zeros(4), WARMUP, {**early, "t": DT})["Jc"] is None
    with pytest.raises(ValueError, match="fewer samples"):
        compute_metrics(active, whole, 0.04, np.zeros(4), WARMUP, fault)


def test_wk_is_null_at_a_rate_that_cannot_carry_its_band_and_the_rest_is_computed():
    n = 2100  # 10.5 s at 200 Hz
    t = np.arange(n) / 200.0
    zeros, zeros4 = np.zeros(n), np.zeros((n, 4))
    trace = lambda a: Trace(dt=1 / 200.0, heave_acc=a * np.sin(W * t), roll_acc=a * np.sin(W * t), pitch_acc=zeros,  # noqa: E731
                            stroke=zeros4, tyre_force=zeros4, cylinder_pressure=zeros4, valve_flow=zeros4)
    out = compute_metrics(trace(1.0), trace(2.0), 0.04, np.zeros(4), WARMUP)
    assert out["metrics"]["wk_rms_m_s2"] is None and out["metrics"]["passive_wk_rms_m_s2"] is None
    assert out["Jc"] == pytest.approx(0.5, rel=1e-9)
    json.dumps(out, allow_nan=False)
