"""pose_errors: localization error of a run log against the ground truth."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.errors import InputError
from ftnav.perception.pose_error import pose_error_series, pose_errors
from ftnav.sim.log import RunLog


def test_prefers_the_navigators_estimate_and_aligns_rows():
    true = np.zeros((5, 3))
    odo = np.full((5, 3), 0.5)
    nav = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0], [0.0, 0.0, 0.1], [0, 0, 0], [0, 0, 0]])
    log = RunLog({"pose_true": true, "pose_est": odo, "tel/nav/pose_est_nav": nav})
    d = pose_errors(log)
    assert d["pose_error_source"] == "tel/nav/pose_est_nav"
    assert d["pose_rmse_m"] == pytest.approx(np.sqrt(0.25 / 5))
    assert d["heading_rmse_rad"] == pytest.approx(np.sqrt(0.01 / 5))
    assert d["pose_max_error_m"] == pytest.approx(0.5)
    assert d["pose_final_error_m"] == 0.0
    assert d["pose_error_samples"] == 5
    # without the navigator's estimate, the dead reckoning is used
    d2 = pose_errors({"pose_true": true, "pose_est": odo})
    assert d2["pose_error_source"] == "pose_est"
    assert d2["pose_rmse_m"] == pytest.approx(np.hypot(0.5, 0.5))


def test_heading_error_wraps_and_nan_rows_are_skipped():
    true = np.array([[0, 0, np.pi - 0.05], [0, 0, 0], [0, 0, 0]])
    est = np.array([[0, 0, -np.pi + 0.05], [np.nan, 0, 0], [0, 0, 0]])
    d = pose_errors({"pose_true": true, "tel/nav/pose_est_nav": est})
    assert d["pose_error_samples"] == 2
    assert d["heading_rmse_rad"] == pytest.approx(np.sqrt(0.1**2 / 2))


def test_missing_arrays_are_typed_errors():
    with pytest.raises(InputError, match="pose_true"):
        pose_errors({"pose_est": np.zeros((2, 3))})
    with pytest.raises(InputError, match="pose_est"):
        pose_errors({"pose_true": np.zeros((2, 3))})
    with pytest.raises(InputError):
        pose_error_series(np.zeros((2, 2)), np.zeros((2, 3)))


@settings(max_examples=50, deadline=None)
@given(dx=st.floats(-5, 5), dy=st.floats(-5, 5), dth=st.floats(-3.1, 3.1),
       th=st.floats(-10, 10))
def test_constant_offset_gives_its_norm(dx, dy, dth, th):
    true = np.array([[1.0, 2.0, th]] * 4)
    est = true + [dx, dy, dth]
    d = pose_errors({"pose_true": true, "pose_est": est})
    assert d["pose_rmse_m"] == pytest.approx(np.hypot(dx, dy), abs=1e-9)
    assert d["heading_rmse_rad"] == pytest.approx(abs(dth), abs=1e-9)
