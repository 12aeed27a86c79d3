"""Fixtures shared by the test modules: the Pinocchio models the laws and kinematics are checked on, the plants of the
controller tests, and one env factory that closes what it made."""

from __future__ import annotations

import gymnasium as gym
import pytest

import robot_envs  # noqa: F401  (registers the envs)
from robot_envs.core.env_table import ENVS
from robot_envs.model import RobotModel

#: The two 7-joint arms the laws, the interaction laws and the kinematics are checked on.
ARMS = ("panda", "kuka_iiwa")


def pytest_generate_tests(metafunc):
    """A test asking for `model` runs on each robot of its module's MODEL_ROBOTS (default ARMS)."""
    if "model" in metafunc.fixturenames:
        metafunc.parametrize("model", getattr(metafunc.module, "MODEL_ROBOTS", ARMS), indirect=True, scope="module")


@pytest.fixture(scope="module")
def model(request) -> RobotModel:
    """The Pinocchio model of one robot (by name), built once per module and robot; the robots are the module's
    MODEL_ROBOTS, or ARMS (test_model.py sets robots.ROBOT_NAMES: every robot, ur5 too where example-robot-data is
    installed)."""
    return RobotModel.from_urdf(request.param)


@pytest.fixture(scope="module")
def plant():
    """The Panda's simulated plant (robot, model of what PyBullet simulates) in a World of its own for the module."""
    from robot_envs.envs.plant import make_plant
    from robot_envs.sim import World

    world = World()
    yield make_plant(world, "panda")
    world.close()


@pytest.fixture(scope="module")
def payload_plant():
    """The Panda's plant carrying an unmodelled 2 kg payload."""
    from robot_envs.envs.plant import make_plant
    from robot_envs.sim import World

    world = World()
    yield make_plant(world, "panda", payload_mass=2.0)
    world.close()


@pytest.fixture
def make_env():
    """make_env(env, **kwargs) -> env, closed at teardown. `env` is a key of the env table ("joint"), a Gymnasium id
    (both made with gymnasium.make, so with its wrappers: use .unwrapped for the env's attributes) or a callable
    (an env class, or a lambda returning an env made elsewhere) called with the keyword arguments."""
    made = []

    def factory(env, **kwargs):
        if isinstance(env, str):
            made.append(gym.make(ENVS[env].id if env in ENVS else env, **kwargs))
        else:
            made.append(env(**kwargs))
        return made[-1]

    yield factory
    for env in made:
        env.close()


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """A test is a bar (CI runs it) or slow (CI does not), not both: so `pytest -m bars` runs what CI's bars run runs.
    Checked on every collection, before -m deselects anything."""
    both = [item.nodeid for item in items if item.get_closest_marker("bars") and item.get_closest_marker("slow")]
    if both:
        raise pytest.UsageError(f"marked both bars and slow (a test is one or the other): {both}")
