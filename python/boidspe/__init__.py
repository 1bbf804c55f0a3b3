"""boids-pe's pipeline as Gymnasium and PettingZoo environments.

Physics, the controller and the scripted or frozen side run as `orchestrator up` runs them,
each its own process in shared memory; Python takes the place of the policies of the teams a
scenario gives `brain = "external"`:

    import boidspe
    env = boidspe.make_vec("scenarios/python-1v1-slow.toml", num_envs=16)   # gymnasium VectorEnv
    env = boidspe.make("scenarios/python-1v1-slow.toml")                    # gymnasium Env
    env = boidspe.make_parallel("scenarios/python-4v1.toml")               # PettingZoo ParallelEnv

Close an env (or let the interpreter exit) to stop its run; nothing stays in /dev/shm.
"""

from ._run import ClosedError, StageError, find_orchestrator
from .env import Env
from .parallel import ParallelEnv
from .vector import VectorEnv

__all__ = ["ClosedError", "Env", "ParallelEnv", "StageError", "VectorEnv", "find_orchestrator", "make", "make_parallel", "make_vec"]


def make_vec(scenario, num_envs=None, **kwargs) -> VectorEnv:
    """A Gymnasium vector env over `scenario`'s arenas (`num_envs` of them if given)."""
    return VectorEnv(scenario, num_envs, **kwargs)


def make(scenario, **kwargs) -> Env:
    """A Gymnasium env over one arena of `scenario`."""
    return Env(scenario, **kwargs)


def make_parallel(scenario, **kwargs) -> ParallelEnv:
    """A PettingZoo parallel env over one arena of `scenario`, one agent per external UAV."""
    return ParallelEnv(scenario, **kwargs)
