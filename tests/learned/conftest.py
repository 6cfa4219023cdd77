import pytest

torch = pytest.importorskip("torch")  # the learned side needs the `learned` extra


@pytest.fixture(autouse=True)
def _one_thread():
    # small nets on a shared 2-core box: one thread is faster and keeps results reproducible
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


#: A training run small enough for a test: sizes, buffers and networks tiny.
TINY_TRAINING = {
    "episodes": 4,
    "n_tasks": [8, 10],
    "n_robots": [3, 4],
    "batch_size": 4,
    "buffer_size": 20,
    "selection_buffer_size": 200,
    "updates_per_episode": 2,
    "hidden": 16,
    "eval_every": 4,
    "eval_instances": 1,
    "checkpoint_every": 4,
}


@pytest.fixture(scope="session")
def tiny_config():
    """``tiny_config(path, **fields)`` writes a TOML training config: :data:`TINY_TRAINING`
    updated with ``fields`` (a field set to None is left out); returns the path."""
    import json

    def write(path, **fields):
        data = {k: v for k, v in {**TINY_TRAINING, **fields}.items() if v is not None}
        text = "".join(f"{k} = {json.dumps(v)}\n" for k, v in data.items())  # JSON scalars/lists are TOML
        path.write_text(text)
        return path

    return write
