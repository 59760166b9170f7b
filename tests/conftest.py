import numpy as np
import pytest
import warp as wp

wp.config.log_level = wp.LOG_WARNING
wp.init()

DEVICES = ["cpu"] + [f"cuda:{i}" for i in range(wp.get_cuda_device_count())]


@pytest.fixture(params=DEVICES)
def device(request):
    """Every Warp device of the machine: the CPU, and each GPU where there is one."""
    return request.param


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
