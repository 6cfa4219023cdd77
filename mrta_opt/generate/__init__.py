"""Instance generator: named families, deterministic per ``(family, n, m, k, seed)``.

``generate(family, n=, m=, seed=)`` returns an :class:`~mrta_opt.instance.Instance`;
``generate_set`` writes one JSON file per seed plus ``manifest.json`` (``mrta-manifest/1``),
all atomically. Same arguments give byte-identical files.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, NamedTuple

from mrta_opt.errors import InputError
from mrta_opt.generate import basic, paper
from mrta_opt.generate.common import check_sizes, family_rng, instance_name
from mrta_opt.generate.options import as_dict, make_options
from mrta_opt.instance import Instance
from mrta_opt.io import dumps, read_json, write_atomic, write_json

MANIFEST_FORMAT = "mrta-manifest/1"


class Family(NamedTuple):
    function: Callable[..., Instance]
    description: str
    n: int
    m: int
    k: int
    options: type


#: name -> (function, one-line description, default n, default m, default k, options dataclass)
FAMILIES: dict[str, Family] = {
    "uniform": Family(basic.uniform, "robots and tasks uniform on a 20x20 map", 20, 5, 3, basic.UniformOptions),
    "clustered": Family(
        basic.clustered, "tasks in Gaussian clusters, robots uniform", 20, 5, 3, basic.ClusteredOptions
    ),
    "paper-static": Family(
        paper.paper_static, "paper Env A: heterogeneous fleet, all robots at t=0", 40, 8, 3, paper.StaticOptions
    ),
    "paper-idealized": Family(
        paper.paper_idealized,
        "paper §5.1: 4 specialists + 1 generalist, 20 tasks, full service feasible",
        20,
        5,
        4,
        paper.IdealizedOptions,
    ),
    "limited-robots": Family(
        paper.limited_robots,
        "paper §5.1: 6 robots, 50 tasks, demand ~3x fleet capacity",
        50,
        6,
        3,
        paper.LimitedOptions,
    ),
    "paper-dynamic": Family(
        paper.paper_dynamic,
        "paper Env B: 50 tasks, 2-3 robots join every 30 time units",
        50,
        15,
        3,
        paper.DynamicOptions,
    ),
    "paper-table2": Family(
        paper.paper_table2,
        "paper Env A calibrated to Table 2 (GA/PSO/auction return and dis cost)",
        20,
        12,
        3,
        paper.Table2Options,
    ),
    "paper-table2-tied": Family(
        paper.paper_table2_tied,
        "paper-table2 with task type tied to location (robots rich in a type start there)",
        20,
        12,
        3,
        paper.TiedOptions,
    ),
    "paper-table2-dynamic": Family(
        paper.paper_table2_dynamic,
        "paper Env B calibrated to Table 2 (online auction return and dis cost)",
        100,
        15,
        3,
        paper.Table2DynamicOptions,
    ),
    # Fig. 10 targets: paper-static with its tasks / robots / both replaced (paper.ShiftOptions)
    "paper-static-new-tasks": Family(
        paper.paper_static_shifted,
        "paper Fig. 10 target: paper-static, tasks with larger demands, clustered",
        40,
        8,
        3,
        paper.NewTasksOptions,
    ),
    "paper-static-new-robots": Family(
        paper.paper_static_shifted,
        "paper Fig. 10 target: paper-static, balanced robots holding less",
        40,
        8,
        3,
        paper.NewRobotsOptions,
    ),
    "paper-static-new-both": Family(
        paper.paper_static_shifted,
        "paper Fig. 10 target: paper-static, tasks and robots both replaced",
        40,
        8,
        3,
        paper.NewBothOptions,
    ),
    # Fig. 10 in Env B: paper-dynamic with its tasks / robots (resources and arrival frequency) / both replaced
    "paper-dynamic-new-tasks": Family(
        paper.paper_dynamic_shifted,
        "paper Fig. 10 Env B target: paper-dynamic, tasks with larger demands, clustered",
        50,
        15,
        3,
        paper.DynamicNewTasksOptions,
    ),
    "paper-dynamic-new-robots": Family(
        paper.paper_dynamic_shifted,
        "paper Fig. 10 Env B target: paper-dynamic, balanced robots holding less, arriving twice as often",
        50,
        15,
        3,
        paper.DynamicNewRobotsOptions,
    ),
    "paper-dynamic-new-both": Family(
        paper.paper_dynamic_shifted,
        "paper Fig. 10 Env B target: paper-dynamic, tasks and robots both replaced",
        50,
        15,
        3,
        paper.DynamicNewBothOptions,
    ),
}


def _family(family: str) -> Family:
    if family not in FAMILIES:
        raise InputError("family", f"unknown family {family!r} (known: {', '.join(FAMILIES)})")
    return FAMILIES[family]


def _sizes(family: str, n: int | None, m: int | None, k: int | None) -> tuple[int, int, int]:
    f = _family(family)
    return (f.n if n is None else n, f.m if m is None else m, f.k if k is None else k)


def generate(
    family: str, *, n: int | None = None, m: int | None = None, k: int | None = None, seed: int, **options: Any
) -> Instance:
    """One instance of ``family``. ``n``/``m``/``k`` default to the family's sizes (k = 3
    everywhere except paper-idealized, k = 4); ``options`` override the family's options
    dataclass (unknown names raise InputError)."""
    f = _family(family)
    n, m, k = _sizes(family, n, m, k)
    check_sizes(n, m, k, seed)
    opts = make_options(f.options, options)
    rng = family_rng(family, int(n), int(m), int(k), int(seed))
    return f.function(rng, instance_name(family, n, m, k, seed), int(n), int(m), int(k), opts)


def idealized_witness(
    *, n: int | None = None, m: int | None = None, k: int | None = None, seed: int, **options: Any
) -> list[list[int]]:
    """The constructed full-service plan of ``generate("paper-idealized", ...)`` (index routes)."""
    n, m, k = _sizes("paper-idealized", n, m, k)
    check_sizes(n, m, k, seed)
    opts = make_options(paper.IdealizedOptions, options)
    rng = family_rng("paper-idealized", n, m, k, seed)
    return paper.idealized_with_witness(rng, instance_name("paper-idealized", n, m, k, seed), n, m, k, opts)[1]


def parse_seeds(text: str) -> list[int]:
    """``"0-9"``, ``"3"`` or ``"0,2,5"`` (ranges and lists may mix: ``"0-2,7"``)."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise InputError("--seeds", f"expected e.g. 0-9, 3 or 0,2,5; got {text!r}") from None
        if a < 0 or b < a:
            raise InputError("--seeds", f"bad range {part!r} (need 0 <= first <= last)")
        if b - a > 100_000:
            raise InputError("--seeds", f"range {part!r} is too long (at most 100000 seeds)")
        seeds.extend(range(a, b + 1))
    if len(set(seeds)) != len(seeds):
        raise InputError("--seeds", f"repeated seeds in {text!r}")
    return seeds


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def generate_set(
    family: str,
    n: int | None,
    m: int | None,
    k: int | None,
    seeds: Iterable[int],
    out_dir: str | os.PathLike,
    **options: Any,
) -> dict[str, Any]:
    """Write ``<name>.json`` for every seed and (re)write ``out_dir/manifest.json``.

    An existing manifest in ``out_dir`` is extended, so a set may hold several sizes or
    families (one generation call per entry of ``parameters``). Every instance is generated
    before anything is written, so bad arguments leave the directory untouched.
    """
    f = _family(family)
    n, m, k = _sizes(family, n, m, k)
    seeds = list(seeds)
    if not seeds:
        raise InputError("seeds", "no seeds given")
    instances = [generate(family, n=n, m=m, k=k, seed=s, **options) for s in seeds]
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(str(out), "exists and is not a directory")
    with folder_lock(out):  # read-modify-write of manifest.json: concurrent calls must not lose entries
        manifest_path = out / "manifest.json"
        manifest = {"format": MANIFEST_FORMAT, "family": family, "parameters": [], "instances": []}
        if manifest_path.exists():
            old = read_json(manifest_path)
            if not isinstance(old, dict) or old.get("format") != MANIFEST_FORMAT:
                raise InputError(str(manifest_path), f"not an {MANIFEST_FORMAT} manifest")
            manifest = old
        call = {
            "family": family,
            "n": n,
            "m": m,
            "k": k,
            "seeds": seeds,
            "options": as_dict(make_options(f.options, options)),
        }
        if call not in manifest["parameters"]:
            manifest["parameters"].append(call)
        families = sorted({p["family"] for p in manifest["parameters"]})
        manifest["family"] = families[0] if len(families) == 1 else families
        entries = {e["file"]: e for e in manifest["instances"]}
        created: list[Path] = []
        try:
            for seed, inst in zip(seeds, instances):
                text = dumps(inst.to_dict())
                file = f"{inst.name}.json"
                if not (out / file).exists():
                    created.append(out / file)
                write_atomic(out / file, text)
                entries[file] = {
                    "file": file,
                    "sha256": _sha256(text),
                    "name": inst.name,
                    "family": family,
                    "seed": seed,
                    "n": inst.n,
                    "m": inst.m,
                    "k": inst.k,
                }
            manifest["instances"] = sorted(
                entries.values(), key=lambda e: (e["family"], e["n"], e["m"], e["k"], e["seed"])
            )
            write_json(manifest_path, manifest)
        except BaseException:  # disk full half-way: no instance files the manifest does not list
            for f in created:
                try:
                    f.unlink()
                except OSError:
                    pass
            raise
    return manifest


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``folder`` itself (made if missing) for the block, so two
    ``mrta generate`` runs into one folder update its manifest one after the other. The folder,
    not a lock file in it, is locked, so the set holds only its instances and manifest."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder, os.O_RDONLY)
    except OSError as exc:
        raise InputError(str(folder), f"cannot write here ({exc.strerror or exc})") from None
    try:
        try:
            import fcntl
        except ImportError:  # no flock (Windows): concurrent runs into one folder are not guarded
            fcntl = None  # type: ignore[assignment]
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError as exc:  # a file system without flock (some network mounts): unguarded
                if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL):
                    raise
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock
