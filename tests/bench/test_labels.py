from mrta_opt.bench.labels import readable_params, variant_labels


def test_readable_params_say_what_the_overrides_mean():
    assert readable_params({"mode": "sample", "n_samples": 16}) == ["16 samples"]
    assert readable_params({"mode": "sample"}) == ["sampling"]
    assert readable_params({"sequencer": "insertion"}) == ["insertion sequencer"]
    assert readable_params({"pop_size": 50, "w": 0.5}) == ["pop size 50", "w 0.5"]
    assert readable_params({"symmetry_breaking": False, "verbose": True}) == ["no symmetry breaking", "verbose"]
    assert readable_params({}) == [] and readable_params(None) == []


def _rows(*variants):
    return [{"solver": s, "params": p, "time_limit": t} for s, p, t in variants]


def test_variant_labels_name_only_what_differs():
    rows = _rows(
        ("ga", {}, 1.0),
        ("ga", {}, 5.0),
        ("greedy", {}, 1.0),
        ("three-layer", {"mode": "sample", "n_samples": 16}, 10.0),
        ("three-layer", {"sequencer": "insertion"}, 10.0),
        ("three-layer", {}, 10.0),
        ("pso", {"pop_size": 50}, 5.0),
        ("pso", {}, 1.0),
    )
    labelled = variant_labels(rows)
    assert [r["label"] for r in labelled] == [
        "ga (1 s)",
        "ga (5 s)",
        "greedy",
        "three-layer (16 samples)",
        "three-layer (insertion sequencer)",
        "three-layer",
        "pso (pop size 50, 5 s)",
        "pso (1 s)",
    ]
    assert [r.solver for r in labelled] == [r["solver"] for r in rows]  # the registered name stays
    assert not any("{" in r.label for r in labelled)


def test_variant_labels_keep_alike_reading_variants_apart():
    rows = _rows(("x", {"a": "1"}, 1.0), ("x", {"a": 1}, 1.0))  # both read "a 1"
    assert len({r.label for r in variant_labels(rows)}) == 2
