"""Docstrings of needle_visualization: ament_pep257 over its directory, in a child process."""
from pathlib import Path
import subprocess
import sys

import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    subprocess.run([sys.executable, '-m', 'ament_pep257.main', '.', 'test'],
                   cwd=Path(__file__).parents[1], check=True)
