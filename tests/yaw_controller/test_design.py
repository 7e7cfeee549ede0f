"""Control design on the linearised model (thesis 5.8, 7.1–7.3) and the controller cores."""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest

from acm_vehicle_model import params as vp
from acm_vehicle_model.reference_model import THESIS_KR, ReferenceParams
from acm_vehicle_sim.studies.evaluation import linear_vs_nonlinear
from yaw_controller.design import design, error_system, lqg_gains, lqg_loop, lqry, p_loop
from yaw_controller.gains import Design, LqgWeights
from yaw_controller.linearize import linearize

PARAMS = vp.load()
OMEGA = np.logspace(-1, 4, 400)


@pytest.fixture(scope="module")
def lin():  # type: ignore[no-untyped-def]
    return linearize(PARAMS)


def mag(sys: control.LTI) -> np.ndarray:
    return np.abs(control.frequency_response(sys, OMEGA).complex).ravel()


def test_minimal_realisation_has_four_stable_states_and_the_thesis_gain(lin) -> None:  # type: ignore[no-untyped-def]
    assert lin.full.nstates == 12
    assert lin.minimal.nstates == 4  # vy, r, roll, roll rate: the thesis's 4 states
    assert np.all(lin.minimal.poles().real < 0.0)
    assert lin.dc_gain_yaw == pytest.approx(THESIS_KR, rel=0.05)
    # the linear model does not depend on μ (cornering stiffness is μ-independent)
    ice = linearize(PARAMS.with_overrides(mu=0.07))
    assert ice.dc_gain_yaw == pytest.approx(lin.dc_gain_yaw, rel=1e-6)


def test_linear_matches_nonlinear_on_the_dry_lane_change(lin, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = linear_vs_nonlinear(PARAMS, lin, tmp_path)
    assert out["linear_vs_nonlinear_yaw_diff_rel"] < 0.05
    assert out["figure"].stat().st_size > 10_000


def test_p_loop_sensitivity_and_model_error_margin(lin) -> None:  # type: ignore[no-untyped-def]
    es = error_system(lin, ReferenceParams())
    assert control.dcgain(es.tf(1, "r")) < 0.0  # our δr sign: rear left reduces the yaw rate
    for gain in (0.7, 0.9, 1.1, 1.3):
        loop = p_loop(es, gain)
        assert mag(loop.s)[0] < 0.2  # low-frequency disturbance from δf suppressed
        assert np.max(mag(loop.t)) < 1.0  # T below 0 dB: > 100 % model-error tolerance (7.5)
    assert mag(p_loop(es, 1.3).s)[0] < mag(p_loop(es, 0.7).s)[0]


def test_lqg_improves_yaw_error_but_hardly_beta(lin) -> None:  # type: ignore[no-untyped-def]
    es = error_system(lin, ReferenceParams())
    kal, lq = lqg_gains(es, LqgWeights())
    loop, ratio_beta, ratio_yaw = lqg_loop(es, kal, lq)
    assert mag(ratio_yaw)[0] < 0.2  # S2/Gw2 small at low frequency (Fig. 7.8)
    assert 0.8 < mag(ratio_beta)[0] < 1.2  # Δβ barely affected (Fig. 7.8)
    assert np.max(mag(loop.t)) < 1.0


def test_lqry_is_lqr_with_output_weighting() -> None:
    sys = control.ss([[0.0, 1.0], [-2.0, -3.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    expected, _, _ = control.lqr(sys.A, sys.B, np.array([[4.0, 0.0], [0.0, 0.0]]), [[0.5]])
    assert np.allclose(lqry(sys, np.array([[4.0]]), np.array([[0.5]])), expected)


def test_design_file_round_trip(tmp_path: Path) -> None:
    gains = design(PARAMS)
    gains.save(tmp_path / "d.json")
    assert Design.load(tmp_path / "d.json") == gains
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ValueError, match="not an acm-yaw-design-1 file"):
        Design.load(tmp_path / "bad.json")


