"""supports() warms the policy cache with the params solve() then uses: a non-default decode or
sequencer loaded the checkpoint a second time, inside the timed solve (1.3-1.8 s against 80 ms)."""

import pytest

pytest.importorskip("torch")

from learned.three_layer import checkpoint, plugin  # noqa: E402
from mrta_opt.generate import generate  # noqa: E402


@pytest.mark.parametrize(
    "params", [dict(decode="pack"), dict(sequencer="none"), dict(decode="argmax", sequencer="insertion"), {}]
)
def test_supports_then_solve_loads_the_checkpoint_once(monkeypatch, params):
    loads = []
    real = checkpoint.load

    def counting(*a, **kw):
        loads.append(a[0] if a else kw.get("path"))
        return real(*a, **kw)

    monkeypatch.setattr(checkpoint, "load", counting)
    plugin._load.cache_clear()
    solver = plugin.ThreeLayerSolver()
    p = plugin.ThreeLayerParams(**params)
    inst = generate("uniform", n=8, m=3, k=3, seed=1)
    assert solver.supports(inst, p) is None
    assert len(loads) == 1
    res = solver.solve(inst, time_limit=10.0, seed=0, params=p)
    assert res.routes is not None
    assert len(loads) == 1, f"solve() loaded the checkpoint again for {params}"
    plugin._load.cache_clear()
