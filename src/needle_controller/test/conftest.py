"""Shared cases: the paper's Table I (phantom) and Table II (liver) targets [m]."""
import numpy as np
import pytest

TABLE_I = np.array([[-20, -20, 85], [0, -20, 85], [20, -20, 85], [-20, 0, 85], [0, 0, 85],
                    [20, 0, 85], [-20, 20, 85], [0, 20, 85], [20, 20, 85]]) * 1e-3
TABLE_II = np.array([[0, 0, 100], [7.5, 7.5, 100], [-7.5, -7.5, 100], [-7.5, 7.5, 100],
                     [7.5, -7.5, 100]]) * 1e-3
K_PHANTOM, K_LIVER = 1 / 0.128, 1 / 0.40


@pytest.fixture
def table_i():
    """Table I targets in the initial tip frame and the phantom curvature."""
    return TABLE_I.copy(), K_PHANTOM


@pytest.fixture
def paper_targets():
    """Tables I and II: targets and the curvature per target."""
    targets = np.vstack([TABLE_I, TABLE_II])
    k = np.r_[np.full(len(TABLE_I), K_PHANTOM), np.full(len(TABLE_II), K_LIVER)]
    return targets, k
