"""
The package's docstrings, checked by ament_pep257 with ROS's convention.

The package directory is passed explicitly, so that the check covers this package whatever the
working directory: the repository root under the project's test run, the package under colcon.
"""
from pathlib import Path

from ament_pep257.main import main
import pytest

PACKAGE = Path(__file__).resolve().parents[1]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[str(PACKAGE), str(PACKAGE / 'test')])
    assert rc == 0, 'Found code style errors / warnings'
