import pytest

torch = pytest.importorskip("torch")  # the learned side needs the `learned` extra


@pytest.fixture(autouse=True)
def _one_thread():
    # small nets on a shared 2-core box: one thread is faster and keeps results reproducible
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)
