"""A Python program that drives a vector env and ends as its argument says, for the lifecycle
tests: `raise` (an exception escapes), `forever` (steps until a signal ends it)."""

import signal
import sys

import boidspe

from conftest import SLOW_1V1

# Ctrl-C raises KeyboardInterrupt, as in a program started from a terminal. A shell without job
# control starts background commands with SIGINT ignored, and Python then leaves it ignored: under
# a CI started that way the Ctrl-C test's SIGINT did nothing and the driver stepped on for good.
signal.signal(signal.SIGINT, signal.default_int_handler)
how, runs = sys.argv[1], sys.argv[2]
env = boidspe.make_vec(SLOW_1V1, num_envs=2, runs_dir=runs)
env.reset(seed=1)
print(env._run.run_id, flush=True)
for _ in range(10):
    env.step(env.action_space.sample())
if how == "raise":
    raise RuntimeError("the program fails")
while True:
    env.step(env.action_space.sample())
