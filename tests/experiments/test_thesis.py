"""Thesis chapter 5 in the closed loop: the six built-ins' outcomes (through the quick, shortened
``reproduce_thesis``: fault at 30 s instead of 60 s, faster initial turn), table.json keys, the
fault metrics, and the full-length timing of the built-in files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ftnav.experiments.thesis import (
    FAULT_KEYS,
    THESIS_SCENARIOS,
    count_false_alarms,
    reproduce_thesis,
    settle_time,
)
from ftnav.metrics import METRIC_KEYS
from ftnav.scenario import load_scenario

DETECT_WITHIN_S = 1.0  # the 0.2 m/s bias is declared within this time after the onset
SETTLE_WITHIN_S = 12.0  # estimate within 5 % of 0.2 m/s (thesis: "about 10 seconds")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("thesis")
    assert reproduce_thesis(out, quick=True) == 0
    rows = json.loads((out / "table.json").read_text())
    return out, {r["scenario"]: r for r in rows}


def test_table_has_required_keys(quick):
    out, rows = quick
    assert sorted(rows) == sorted(THESIS_SCENARIOS)
    for r in rows.values():
        for k in (*METRIC_KEYS, *FAULT_KEYS):
            assert k in r, k
    assert (out / "variants.json").exists()
    assert (out / "fig5_1.png").stat().st_size > 1000


def test_fault_free_reach_goal_without_false_alarm(quick):
    _, rows = quick
    for kind in ("static", "dynamic"):
        r = rows[f"thesis_{kind}_nofault"]
        assert r["success"] and not r["collided"], r
        assert r["false_alarms"] == 0
        assert r["fault_onset_s"] is None and r["detection_delay_s"] is None
        assert r["goal_error_m"] <= 0.1 + 1e-9


@pytest.mark.parametrize("kind", ["static", "dynamic"])
def test_fault_detected_and_accommodated(quick, kind):
    _, rows = quick
    for case in ("fault", "accommodated"):
        r = rows[f"thesis_{kind}_{case}"]
        assert r["false_alarms"] == 0
        delay = r["detection_delay_s"]
        assert delay is not None and 0.0 <= delay <= DETECT_WITHIN_S
    acc = rows[f"thesis_{kind}_accommodated"]
    assert acc["success"] and not acc["collided"]
    assert acc["settle_time_s"] is not None and acc["settle_time_s"] <= SETTLE_WITHIN_S
    assert np.allclose(acc["theta_final"], [0.2, 0.2], atol=0.01)


def test_unequal_bias_needs_per_wheel_accommodation(quick):
    out, _ = quick
    v = {r["variant"]: r for r in json.loads((out / "variants.json").read_text())}
    per = v["unequal, per-wheel accommodation"]
    assert per["success"] and per["isolated"] == "right"
    assert np.allclose(per["theta_final"], [0.0, 0.2], atol=0.01)
    # without accommodation the unequal bias turns the robot far more than the accommodated one
    assert v["unequal, no accommodation"]["turned_after_onset_rad"] > per["turned_after_onset_rad"]


def test_builtins_still_running_at_the_onset():
    for name in THESIS_SCENARIOS:
        sc = load_scenario(name)
        assert sc.model.navigator.name == "planned"
        assert sc.goal_xy_m.tolist() == [2.6, 0.0]
        if "nofault" in name:
            assert not sc.faults
        else:
            (f,) = sc.faults
            assert (f.onset_s, f.bias_left_mps, f.bias_right_mps) == (60.0, 0.2, 0.2)
        assert sc.model.diagnosis.enabled
        assert sc.model.diagnosis.accommodate == name.endswith("accommodated")
        # 2.6 m at v_max, plus the initial turn, take longer than the 60 s onset
        turn_s = 2 * math.pi / sc.model.navigator.params["spin_w_radps"]
        assert turn_s + 2.6 / sc.v_max_mps > 60.0 + 10.0


def test_settle_time_edge_cases():
    t = np.arange(0.0, 10.0, 1.0)
    assert settle_time(t, np.zeros((10, 2)), [0.2, 0.2], 0.0) is None  # never reaches
    assert settle_time(t, np.zeros((10, 2)), [0.0, 0.0], 0.0) is None  # no fault
    th = np.full((10, 2), 0.2)
    th[6] = 0.0  # leaves the band once: settles after it
    assert settle_time(t, th, [0.2, 0.2], 2.0) == 5.0
    # unequal: the band is 5 % of the largest bias, for every wheel
    assert settle_time(t, np.tile([0.009, 0.2], (10, 1)), [0.0, 0.2], 0.0) == 0.0
    assert settle_time(t, np.tile([0.011, 0.2], (10, 1)), [0.0, 0.2], 0.0) is None


def test_false_alarm_episodes_counted_before_onset():
    t = np.arange(20.0)
    r = np.zeros((20, 3))
    r[1:4, 2] = 1.0  # episode 1
    r[8:12, 0] = 1.0  # episode 2 (4 samples: counted once)
    r[15:19, 1] = 1.0  # after the onset: not counted
    thr = np.full((20, 3), 0.5)
    assert count_false_alarms(t, r, thr, 3) == 3
    assert count_false_alarms(t, r, thr, 3, before_s=14.0) == 2
    assert count_false_alarms(t, r, thr, 5) == 0
