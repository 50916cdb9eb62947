"""
The package's code style, checked by ament_flake8 with ROS's configuration.

The package directory is passed explicitly, so that the check covers this package whatever the
working directory: the repository root under the project's test run, the package under colcon.
"""
from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

PACKAGE = Path(__file__).resolve().parents[1]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=[str(PACKAGE)])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
