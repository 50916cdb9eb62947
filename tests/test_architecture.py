"""The pure cores do not import rclpy: only *_node.py modules wire ROS to them."""
from pathlib import Path
import subprocess
import sys

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'
CORE_PACKAGES = ['needle_model', 'needle_controller', 'needle_estimator', 'needle_tracker',
                 'robot_driver',
                 'sim_plant', 'needle_bag_tools', 'needle_visualization']
#: The parameter rules of needle_common, which the cores and tools use without ROS.
PURE_COMMON = ['needle_common.param_spec', 'needle_common.param_files']


def core_modules():
    for pkg in CORE_PACKAGES:
        for path in sorted((SRC / pkg / pkg).glob('*.py')):
            if not path.stem.endswith('_node') and path.stem != '__init__':
                yield f'{pkg}.{path.stem}'
    yield from PURE_COMMON


@pytest.mark.parametrize('module', list(core_modules()))
def test_core_module_imports_no_rclpy(module):
    code = f'import sys, {module}; sys.exit(3 if "rclpy" in sys.modules else 0)'
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, \
        f'{module} imports rclpy (exit {done.returncode}): {done.stderr[-2000:]}'
