"""latency_benchmark: which CAN frame a sample or a goal's first command caused, and when."""
from needle_experiments.latency_benchmark import chains, first_command_delay
import numpy as np
import pytest


def test_each_sample_is_followed_through_its_state_and_changed_command_to_the_next_frame():
    # fused: state at 1.002, command at 1.003 (changed), frame at 1.004
    samples = [(1.000, 0.990),
               (1.100, 1.090),      # fused, but its command repeats the one before: no new frame
               (1.200, 1.190),      # never fused (rejected): no state carries its stamp
               (1.300, 1.290)]      # fused, changed command, frame 1.5 ms later
    # an older state (prediction) published after the sample: not its state
    states = [(1.0005, 0.900),
              (1.002, 0.990), (1.101, 1.090), (1.301, 1.290)]
    commands = [(1.003, 0.005, 1.0), (1.102, 0.005, 1.0), (1.302, 0.005, -1.0)]
    frames = [1.0035, 1.0040, 1.2, 1.3035]
    published, lat = chains(samples, states, commands, frames)
    assert published.tolist() == [1.000, 1.300]
    assert np.allclose(lat, [[0.002, 0.001, 0.0005, 0.0035],
                             [0.001, 0.001, 0.0015, 0.0035]])


def test_a_state_long_before_any_command_is_not_steering():
    published, lat = chains([(1.0, 0.99)], [(1.001, 0.99)], [(1.2, 0.005, 1.0)], [1.21])
    assert len(published) == 0 and lat.shape == (0, 4)


def test_first_command_delay_runs_from_the_first_moving_command_to_the_next_frame():
    commands = [(10.0, 0.0, 0.0), (10.5, 0.005, 0.0), (10.6, 0.005, 1.0)]
    frames = [10.2, 10.52, 10.61]
    assert first_command_delay(commands, frames, 10.0, 11.0) == pytest.approx(0.02)
