"""Benchmark jobs: what to run (instance × solver × params × seed × time limit) and its stable key.

An instance is identified by the SHA-256 of its canonical JSON text (sorted keys, no
whitespace), so the same instance stored under another file name or formatting is the same
instance; params are canonical JSON too, so ``{"a":1,"b":2}`` and ``{"b":2,"a":1}`` are one job.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from mrta_opt import fields
from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.io import read_json

#: Files in an instance folder that are not instances.
NON_INSTANCE_FILES = {"manifest.json", "best_known.json"}
#: Seeds the results store holds (a signed 64-bit SQLite INTEGER).
MAX_SEED = 2**63 - 1


def canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class InstanceRef:
    """One instance as the runner ships it: canonical JSON text plus what the store indexes."""

    sha256: str
    name: str
    set_name: str
    path: str
    n: int
    m: int
    k: int
    text: str = field(repr=False)

    @classmethod
    def from_instance(cls, inst: Instance, *, set_name: str = "", path: str = "") -> InstanceRef:
        text = canonical_json(inst.to_dict())
        return cls(
            sha256=hashlib.sha256(text.encode()).hexdigest(),
            name=inst.name or Path(path).stem,
            set_name=set_name,
            path=path,
            n=inst.n,
            m=inst.m,
            k=inst.k,
            text=text,
        )

    def load(self) -> Instance:
        return Instance.from_dict(json.loads(self.text))


@dataclass(frozen=True)
class Job:
    """One (instance, solver, params, seed, time limit) run. ``solver`` is a registered name or,
    for benchmarking the runner itself, a picklable Solver object (stored under its ``name``)."""

    instance: InstanceRef
    solver: Any
    seed: int
    time_limit: float
    params: Mapping[str, Any] | None = None
    kind: str = "static"

    @property
    def solver_name(self) -> str:
        return self.solver if isinstance(self.solver, str) else self.solver.name

    @property
    def params_json(self) -> str:
        return canonical_json(dict(self.params or {}))

    @property
    def key(self) -> tuple[str, str, str, str, int, float]:
        """The store's UNIQUE key: a job with this key is never run or stored twice."""
        return (
            self.kind,
            self.instance.sha256,
            self.solver_name,
            self.params_json,
            int(self.seed),
            float(self.time_limit),
        )


def instance_files(paths: Sequence[str | os.PathLike]) -> list[tuple[Path, str]]:
    """(file, set name) for every instance named by ``paths``: files as given; a folder by its
    ``manifest.json`` when present, else every ``*.json`` except manifest/best_known."""
    out: list[tuple[Path, str]] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            out += [(f, p.name) for f in _folder_files(p)]
        elif p.is_file():
            out.append((p, p.parent.name))
        else:
            raise InputError("--instances", f"{p}: no such file or directory")
    if not out:
        raise InputError("--instances", f"no instance files in {', '.join(map(str, paths))}")
    return out


def _folder_files(folder: Path) -> list[Path]:
    manifest = folder / "manifest.json"
    if manifest.is_file():
        names = _manifest_names(read_json(manifest), manifest)
        files = [folder / nm for nm in names]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise InputError(str(manifest), f"lists missing files: {', '.join(missing[:3])}")
        return files
    return sorted(f for f in folder.glob("*.json") if f.name not in NON_INSTANCE_FILES)


def _manifest_names(data: Any, where: Path) -> list[str]:
    """File names from a manifest: a list of names or of objects with a file/path/name field,
    or an object holding such a list under ``instances`` or ``files``."""
    if isinstance(data, dict):
        for key in ("instances", "files"):
            if key in data:
                return _manifest_names(data[key], where)
        raise InputError(str(where), "expected an 'instances' list")
    if not isinstance(data, list):
        raise InputError(str(where), "expected a list of instance files")
    names = []
    for i, item in enumerate(data):
        if isinstance(item, str):
            nm = item
        elif isinstance(item, dict):
            nm = item.get("file") or item.get("path") or item.get("name")
            if not isinstance(nm, str):
                raise InputError(f"{where}[{i}]", "expected a 'file' field")
        else:
            raise InputError(f"{where}[{i}]", "expected a file name")
        names.append(nm if nm.endswith(".json") else nm + ".json")
    return names


def load_instances(paths: Sequence[str | os.PathLike]) -> list[InstanceRef]:
    refs = []
    for f, set_name in instance_files(paths):
        fields.file_name(f)  # a non-UTF-8 name is refused by its bytes before it is printed anywhere
        try:
            inst = Instance.load(f)
        except InputError as exc:  # say which file: a folder may hold a stray non-instance JSON
            where = str(f)
            if exc.field.startswith(where):
                raise
            raise InputError(
                f"{where}: {exc.field}" if exc.field else where,
                exc.problem
                + (
                    " (not an instance file? move it out of the instance folder or list the "
                    "instances in a manifest.json)"
                    if f.parent.is_dir() and exc.field == "format"
                    else ""
                ),
            ) from None
        # absolute, so best_known.json beside it is found whatever the report's working directory
        refs.append(InstanceRef.from_instance(inst, set_name=set_name, path=str(f.resolve())))
    return refs


def check_seeds(seeds: Sequence[int], field: str = "--seeds") -> None:
    """Every seed fits the store's integer: 0 <= seed <= 2**63 - 1."""
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise InputError(
                field,
                f"seed {seed} is out of range: seeds are integers from 0 to 2**63-1 "
                f"({MAX_SEED}), what the results store holds",
            )


def make_jobs(
    instances: Iterable[InstanceRef],
    solvers: Sequence[Any],
    seeds: Sequence[int],
    time_limit: float,
    params: Mapping[str, Mapping[str, Any]] | None = None,
) -> list[Job]:
    """Every (instance, solver, seed) job; ``params`` maps solver name -> overrides."""
    time_limit = fields.time_limit(time_limit, "--time-limit")
    check_seeds([int(s) for s in seeds])
    params = params or {}
    jobs = []
    for ref in instances:
        for s in solvers:
            name = s if isinstance(s, str) else s.name
            for seed in seeds:
                jobs.append(
                    Job(instance=ref, solver=s, seed=int(seed), time_limit=float(time_limit), params=params.get(name))
                )
    return jobs
