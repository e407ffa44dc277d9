"""Loading pybullet 3.2.7's bundled MinitaurGymEnv without its old gym.

`pybullet_envs/__init__.py` registers every env with an old `gym` that does
not install on current Pythons, and `minitaur_gym_env.py` imports `gym`,
`gym.spaces` and `gym.utils.seeding` at module level. Neither is needed to
step the robot: this module puts a minimal stand-in for those three names
into `sys.modules` (only when no real `gym` is importable) and loads
`pybullet_envs` as a bare namespace whose `__init__` is never executed.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types

import numpy as np

_LOADED: types.ModuleType | None = None


def _gym_stand_in() -> None:
    if importlib.util.find_spec("gym") is not None:
        return
    gym = types.ModuleType("gym")

    class Env:  # the base class MinitaurGymEnv derives from
        metadata: dict = {}

    class Box:
        def __init__(self, low, high, dtype=np.float32):
            self.low = np.asarray(low, dtype=dtype)
            self.high = np.asarray(high, dtype=dtype)
            self.shape = self.low.shape

    def np_random(seed=None):
        rng = np.random.RandomState(seed)
        return rng, seed

    spaces = types.ModuleType("gym.spaces")
    spaces.Box = Box
    utils = types.ModuleType("gym.utils")
    seeding = types.ModuleType("gym.utils.seeding")
    seeding.np_random = np_random
    utils.seeding = seeding
    gym.__version__ = "0.26.2"  # read by minitaur_gym_env at class creation
    gym.Env = Env
    gym.spaces = spaces
    gym.utils = utils
    sys.modules.update({"gym": gym, "gym.spaces": spaces, "gym.utils": utils, "gym.utils.seeding": seeding})


def _bare_package(name: str) -> None:
    """Registers package `name` without running its `__init__`."""
    if name in sys.modules:
        return
    spec = importlib.util.find_spec(name)
    if spec is None or spec.submodule_search_locations is None:
        raise ImportError(
            f"{name} is not installed: the reference simulator needs pybullet==3.2.7 "
            "(pip install -r reference/requirements.txt)"
        )
    module = types.ModuleType(name)
    module.__path__ = list(spec.submodule_search_locations)
    module.__file__ = spec.origin
    sys.modules[name] = module


def minitaur_gym_env() -> types.ModuleType:
    """The `pybullet_envs.minitaur.envs.minitaur_gym_env` module."""
    global _LOADED
    if _LOADED is None:
        import pybullet  # noqa: F401  (fails clearly when pybullet is missing)

        _gym_stand_in()
        for name in ("pybullet_envs", "pybullet_envs.minitaur", "pybullet_envs.minitaur.envs"):
            _bare_package(name)
        _LOADED = importlib.import_module("pybullet_envs.minitaur.envs.minitaur_gym_env")
    return _LOADED


def make_reference(on_rack: bool = False, self_collision: bool = True, **overrides):
    """MinitaurGymEnv as the paper's setup has it: the accurate motor model
    (2 ms physics, 10 ms control, kp 1, kd 0.02), motor-angle actions
    (`leg_model_enabled=False`, this project converts leg poses itself), no
    observation noise. Everything else is MinitaurGymEnv's own default."""
    mod = minitaur_gym_env()
    kwargs = dict(
        accurate_motor_model_enabled=True,
        leg_model_enabled=False,
        motor_kp=1.0,
        motor_kd=0.02,
        on_rack=on_rack,
        self_collision_enabled=self_collision,
        hard_reset=True,
        render=False,
    )
    kwargs.update(overrides)
    return mod.MinitaurGymEnv(**kwargs)
