"""
Experiment definitions (config/experiments/*.yaml), loaded and checked.

An experiment names the plant, the gains and the goals: fixed targets
(Tables I, II), moving targets (Table III), or a trajectory (eq. 24), with
the paper's figures beside them, the repetitions and the seed. SI units.
"""
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Optional

from needle_common.param_spec import ConfigError
import yaml

from .paths import Trajectory, trajectory_from


@dataclass(frozen=True)
class MovingTarget:
    """Target displacement during the insertion (sim_plant's target coil)."""

    displacement: tuple
    start: float
    duration: float


@dataclass(frozen=True)
class Goal:
    """One trial's goal: a target point, or a trajectory."""

    target: Optional[tuple] = None
    paper_error: Optional[float] = None
    moving: Optional[MovingTarget] = None
    trajectory: Optional[Trajectory] = None

    @property
    def kind(self) -> str:
        return 'trajectory' if self.trajectory else 'moving' if self.moving else 'point'


@dataclass(frozen=True)
class Experiment:
    name: str
    title: str
    goals: tuple
    plant: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    estimator: dict = field(default_factory=dict)
    driver: dict = field(default_factory=dict)
    repetitions: int = 1
    seed: int = 1

    def trials(self):
        """(trial number from 1, goal, repetition from 0, seed) of every trial."""
        n = 0
        for rep in range(self.repetitions):
            for goal in self.goals:
                n += 1
                yield n, goal, rep, self.seed + n - 1


def _vector(value, where):
    if not (isinstance(value, (list, tuple)) and len(value) == 3
            and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
        raise ConfigError(f'{where} = {value!r}: must be three finite numbers [m]')
    return tuple(float(v) for v in value)


def goal_from(raw, where) -> Goal:
    """Check one goal mapping as an experiment lists it; ConfigError names ``where``."""
    if not isinstance(raw, dict):
        raise ConfigError(f'{where} = {raw!r}: must be a mapping')
    unknown = set(raw) - {'target', 'paper_error', 'moving', 'trajectory'}
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    if ('target' in raw) == ('trajectory' in raw):
        raise ConfigError(f'{where}: give exactly one of target and trajectory')
    moving = None
    if 'moving' in raw:
        m = raw['moving']
        moving = MovingTarget(_vector(m.get('displacement'), f'{where}.moving.displacement'),
                              float(m.get('start', 0.0)), float(m.get('duration', 0.0)))
    paper = raw.get('paper_error')
    if paper is not None and not (isinstance(paper, (int, float)) and paper >= 0):
        raise ConfigError(f'{where}.paper_error = {paper!r}: must be a length >= 0 [m]')
    trajectory = None
    if 'trajectory' in raw:
        try:
            trajectory = trajectory_from(raw['trajectory'])
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where}.trajectory = {raw['trajectory']!r}: {exc}") from None
    return Goal(target=_vector(raw['target'], f'{where}.target') if 'target' in raw else None,
                paper_error=paper, moving=moving, trajectory=trajectory)


def load(path) -> Experiment:
    """Read and check an experiment file; ConfigError names the bad entry."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f'experiment {path}: {exc}') from None
    where = path.name
    for key in ('name', 'goals'):
        if key not in raw:
            raise ConfigError(f"{where}: missing '{key}'")
    unknown = set(raw) - {'name', 'title', 'goals', 'plant', 'controller', 'estimator', 'driver',
                          'repetitions', 'seed'}
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    goals = tuple(goal_from(g, f'{where}: goals[{i}]') for i, g in enumerate(raw['goals']))
    if not goals:
        raise ConfigError(f'{where}: goals is empty')
    reps = raw.get('repetitions', 1)
    if not isinstance(reps, int) or reps < 1:
        raise ConfigError(f'{where}: repetitions = {reps!r}: must be an integer >= 1')
    return Experiment(name=str(raw['name']), title=str(raw.get('title', raw['name'])), goals=goals,
                      plant=dict(raw.get('plant') or {}),
                      controller=dict(raw.get('controller') or {}),
                      estimator=dict(raw.get('estimator') or {}),
                      driver=dict(raw.get('driver') or {}),
                      repetitions=reps, seed=int(raw.get('seed', 1)))
