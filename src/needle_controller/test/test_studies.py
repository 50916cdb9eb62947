"""The Section VI study (Fig. 2) and the Fig. 3 path."""
from needle_controller.bound_study import run_study, sample_cases
from needle_controller.design_study import main
from needle_controller.reachability import torus_condition
from needle_controller.tracking_study import run_fig3, Spiral
import numpy as np
import pytest


def test_study_has_no_violations_and_is_converged():
    """Its runtime is a figure of docs/figures.md (design_study --out DIR), not a test."""
    res = run_study(runs=1000, seed=1)
    assert res.checked.all() and res.violations == 0
    half = run_study(runs=1000, seed=1, step=1 / 32)
    assert half.violations == 0
    assert abs(half.max_ratio - res.max_ratio) < 0.01 * res.max_ratio
    assert np.allclose(half.error, res.error, rtol=1e-6, atol=1e-12)


def test_study_cases_follow_section_vi():
    k, e0, lam = sample_cases(5000, np.random.default_rng(2))
    assert np.all((1 <= k) & (k <= 20)) and np.all((1 <= lam) & (lam <= 100))
    assert np.all(e0[:, 0] == 0) and np.all((-2 / k <= e0[:, 1]) & (e0[:, 1] <= 0))
    assert np.all((0 <= e0[:, 2]) & (e0[:, 2] <= 2 / k)) and torus_condition(e0, k).all()


def test_design_study_cli_writes_the_plot(tmp_path, capsys):
    main(['--runs', '200', '--seed', '3', '--out', str(tmp_path), '--step', '1/8'])
    out = capsys.readouterr().out
    assert 'runs violating beta_1 (14): 0 of 200' in out
    assert (tmp_path / 'fig2_error_bound.png').stat().st_size > 10_000


def test_spiral_starts_at_origin_misaligned_by_4_6_deg_and_curvature_is_right():
    spiral = Spiral()
    p, v, _ = spiral.derivatives(0.0)
    assert np.allclose(p, 0)
    assert np.degrees(np.arccos(v[2] / np.linalg.norm(v))) == pytest.approx(4.57, abs=0.01)
    t = np.linspace(0.5, 24.5, 49)
    h = 1e-4
    before, now, after = (spiral.derivatives(t + dt)[0] for dt in (-h, 0.0, h))
    dp, ddp = (after - before) / (2 * h), (after - 2 * now + before) / h ** 2
    numeric = np.linalg.norm(np.cross(dp, ddp), axis=-1) / np.linalg.norm(dp, axis=-1) ** 3
    assert np.allclose(spiral.curvature(t), numeric, rtol=1e-5)
    assert spiral.curvature(0.0) == pytest.approx(1 / 0.3, rel=0.01)


def test_tracking_corrects_the_initial_misalignment():
    res = run_fig3(duration=4.0, rate=10_000.0)     # above the 5.4 kHz stability limit
    assert res.error.max() < 1.5e-3 and res.error[-1] < 0.7e-3
    assert res.onset(1.5e-3)[0] == pytest.approx(4.0, abs=1e-3)    # never above 1.5 mm
