import numpy as np

from sim_plant.tissue_motion import TargetMotion


def test_ramp():
    m = TargetMotion(displacement=(0.0, -0.01, 0.0), start=2.0, duration=10.0)
    assert np.allclose(m.offset(0.0), 0) and np.allclose(m.offset(2.0), 0)
    assert np.allclose(m.offset(7.0), [0, -0.005, 0]) and np.allclose(m.offset(30.0),
                                                                      [0, -0.01, 0])
