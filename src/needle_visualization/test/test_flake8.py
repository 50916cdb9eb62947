"""Code style of needle_visualization: ament_flake8 over its directory, in a child process."""
from pathlib import Path
import subprocess
import sys

import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    # a child: flake8 forks workers, and a fork of a test process running rclpy can crash
    subprocess.run([sys.executable, '-m', 'ament_flake8.main'], cwd=Path(__file__).parents[1],
                   check=True)
