"""
The sim and rig parameter profiles, found in the installed share/ (never the checkout).

A node's parameters in profile P are ``config/PKG.yaml`` (values both profiles
share; absent for a node of one profile only) then ``config/P/PKG.yaml`` (the
profile's own), then any user override files, read in that order: ROS merges
several ``--params-file`` in the order given, a later value replacing an
earlier one. Each default is written once, in one of those files. The files
are installed from the repository's top-level ``config/`` into
``share/needle_bringup/config/`` (setup.py).
"""

import os
from pathlib import Path
from typing import List

from needle_common.param_files import merge, section_matches
from needle_common.topics import qualified
import yaml

PACKAGE = 'needle_bringup'
PROFILES = ('sim', 'rig')
PARAMS_KEY = 'ros__parameters'
#: Where the user's own files go (calibration results, overrides): never the installed configs.
USER_CONFIG_ENV = 'NEEDLE_CONFIG_HOME'


def _index_prefix(package: str) -> Path:
    """Find the install prefix of ``package`` in the ament index on AMENT_PREFIX_PATH."""
    try:
        from ament_index_python.packages import get_package_prefix
    except ImportError:
        for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
            marker = (
                Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
            )
            if prefix and marker.is_file():
                return Path(prefix)
        raise LookupError(
            f'package {package!r} not found on AMENT_PREFIX_PATH (source the workspace)'
        )
    return Path(get_package_prefix(package))


def share_dir(package: str = PACKAGE) -> Path:
    """share/PACKAGE of the installed package."""
    return _index_prefix(package) / 'share' / package


def executable(package: str, name: str) -> Path:
    """Return the installed executable lib/PACKAGE/NAME (where ``ros2 run`` looks)."""
    return _index_prefix(package) / 'lib' / package / name


def config_dir() -> Path:
    """Return the installed copy of the repository's config/."""
    return share_dir() / 'config'


def experiment_file(name: str) -> Path:
    """Return an experiment definition by name (installed config/experiments/NAME.yaml)."""
    return config_dir() / 'experiments' / f'{name}.yaml'


def params_files(profile: str, package: str, root: Path = None) -> List[Path]:
    """List the parameter files of ``package`` in ``profile``, in the order a node reads them."""
    if profile not in PROFILES:
        raise ValueError(f'profile {profile!r}: one of {", ".join(PROFILES)}')
    root = config_dir() if root is None else root
    files = [
        p for p in (root / f'{package}.yaml', root / profile / f'{package}.yaml') if p.is_file()
    ]
    if not files:
        raise LookupError(f'no parameter file of {package} in profile {profile} under {root}')
    return files


def nest(flat: dict) -> dict:
    """{'a.b': 1} -> {'a': {'b': 1}} (nested input passes through)."""
    out = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split('.')
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = nest(value) if isinstance(value, dict) else value
    return out


def file_params(path: Path, package: str, namespace: str = '/') -> dict:
    """
    Return the nested ``ros__parameters`` node ``package`` in ``namespace`` takes from a file.

    Those of every top-level section that applies to it (its name, a wildcard), merged in
    file order as rclpy takes them; {} if none.
    """
    raw = yaml.safe_load(Path(path).read_text()) or {}
    fqn = qualified(package, namespace)
    params = {}
    for section, body in raw.items():
        if isinstance(section, str) and section_matches(section, fqn):
            params = merge(params, (body or {}).get(PARAMS_KEY) or {})
    return params


def load(profile: str, package: str, overrides=(), root: Path = None) -> dict:
    """Merge the nested parameters of ``package`` in ``profile``, then ``overrides`` files."""
    params = {}
    for path in [*params_files(profile, package, root), *overrides]:
        params = merge(params, file_params(path, package))
    return params


def node_file(folder: Path, package: str, params: dict, namespace: str = '/') -> Path:
    """
    Write the nested ``params`` of node ``package`` to folder/PACKAGE.yaml; return its path.

    Its section is the node's name in the root namespace, else its fully qualified name, as
    a node there takes only a section that names it so (or a wildcard).
    """
    section = package if namespace.strip('/') == '' else qualified(package, namespace)
    path = Path(folder) / f'{package}.yaml'
    path.write_text(yaml.safe_dump({section: {PARAMS_KEY: params}}, sort_keys=False))
    return path


def flatten(params: dict, prefix: str = '') -> dict:
    """Flatten {'a': {'b': 1}} to {'a.b': 1}, as ROS names nested parameters."""
    out = {}
    for key, value in params.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def user_config_dir() -> Path:
    """
    Return the user's configuration directory.

    $NEEDLE_CONFIG_HOME, else $XDG_CONFIG_HOME/needle_steering, else
    ~/.config/needle_steering.
    """
    if os.environ.get(USER_CONFIG_ENV):
        return Path(os.environ[USER_CONFIG_ENV])
    base = os.environ.get('XDG_CONFIG_HOME') or Path.home() / '.config'
    return Path(base) / 'needle_steering'
