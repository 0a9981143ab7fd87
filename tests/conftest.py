import numpy as np
import pytest

import dualarm as da


@pytest.fixture(scope="session")
def sda10():
    return da.load_robot("sda10")


@pytest.fixture(scope="session")
def sda10_carrier():
    return da.load_robot("sda10", carrier="planar")


@pytest.fixture(scope="session")
def baxter():
    return da.load_robot("baxter")


@pytest.fixture(scope="session", params=["sda10", "sda10_carrier", "baxter"])
def any_robot(request):
    return request.getfixturevalue(request.param)


def random_state(robot, rng, n=1):
    lim = robot.limits
    q = rng.uniform(lim.q_min, lim.q_max, size=(n, robot.nv))
    v = rng.uniform(-1, 1, size=(n, robot.nv)) * lim.v_max
    a = rng.uniform(-1, 1, size=(n, robot.nv)) * lim.a_max
    return q, v, a


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
