"""
Code style of the integration tests: ament's flake8 and pep257 checks on tests/.

Each package checks its own code (src/*/test/test_flake8.py and test_pep257.py); tests/ is the
only Python outside the packages. Each check runs in a child process in the directory it checks:
flake8 forks its workers, and a fork of a pytest process whose earlier tests ran rclpy (DDS
threads) can crash with a segmentation fault.
"""
from pathlib import Path
import subprocess
import sys

import pytest

TESTS = Path(__file__).resolve().parent


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    subprocess.run([sys.executable, '-m', 'ament_flake8.main'], cwd=TESTS, check=True)


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    subprocess.run([sys.executable, '-m', 'ament_pep257.main', '.'], cwd=TESTS, check=True)
