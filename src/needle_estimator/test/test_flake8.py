"""Code style of needle_estimator: ament_flake8 over its own directory, from any cwd."""
from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=[str(Path(__file__).resolve().parents[1])])
    assert rc == 0, f'{len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
