"""Session-wide fixtures: the bundled Scorbot, example-robot-data's double pendulum, and
10^4 seeded random states inside the joint limits with |dq| <= 3 rad/s."""

from __future__ import annotations

import signal
import threading

import numpy as np
import pytest

# A pytest-xdist worker may run with SIGINT ignored, and a child process inherits an ignored signal:
# the tests that send Ctrl-C to a subprocess need the default disposition, which Python's own
# handler passes on (a handled signal is reset to the default in the child at exec).
if threading.current_thread() is threading.main_thread():
    signal.signal(signal.SIGINT, signal.default_int_handler)

from toolkit import load_model
from toolkit.dynamics import Dynamics
from toolkit.robots import example_robot_data_urdf
from toolkit.sampling import random_states

N_STATES = 10_000


@pytest.fixture(scope="session")
def scorbot():
    return load_model()


@pytest.fixture(scope="session")
def dyn(scorbot):
    return Dynamics(scorbot)


@pytest.fixture(scope="session")
def states(scorbot):
    q, dq = random_states(scorbot, N_STATES, seed=12345)
    assert np.all(q >= scorbot.lower) and np.all(q <= scorbot.upper), "states must lie inside the joint limits"
    return q, dq


@pytest.fixture(scope="session")
def pendulum():
    return load_model(example_robot_data_urdf("double_pendulum"), geometry=False)
