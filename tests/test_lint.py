"""
Code style of the integration tests: ament's flake8 and pep257 checks on tests/.

Each package checks its own code (src/*/test/test_flake8.py and test_pep257.py); tests/ is the
only Python outside the packages. The directory is passed explicitly, whatever the working
directory.
"""
from pathlib import Path

from ament_flake8.main import main_with_errors
from ament_pep257.main import main as pep257_main
import pytest

TESTS = Path(__file__).resolve().parent


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=[str(TESTS)])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = pep257_main(argv=[str(TESTS)])
    assert rc == 0, 'Found code style errors / warnings'
