"""Docstrings of needle_common: ament_pep257 over its own directory, from any cwd."""
from pathlib import Path

from ament_pep257.main import main
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    package = Path(__file__).resolve().parents[1]
    assert main(argv=[str(package), str(package / 'test')]) == 0, 'pep257 errors, listed above'
