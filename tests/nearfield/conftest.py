import numba
import pytest


@pytest.fixture
def one_thread():
    """Run a test with one numba thread (repeatable timing on a shared 2-core machine), then restore."""
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)
