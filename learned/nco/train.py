"""``nco`` training: REINFORCE with a POMO shared baseline, or behaviour cloning
(``objective = "clone"``, :mod:`learned.nco.clone`), on the device the config names (a GPU
when ``device = "auto"`` and torch sees one; CPU otherwise).

Cloning steps draw ``clone_batch`` labels (:meth:`learned.nco.clone.Data.step`) and take one Adam
step on the teacher-forced loss. A fresh run may start from another run's weights (``init``:
fine-tuning a cloned policy with the shared baseline, ``rollouts`` >= 32 and ``min_batch``
instances per step).

Every step draws a batch of instances of one size (family, n, m, K and open/closed routes drawn
per step; seeds from 10**6 up, disjoint from every committed set and from the validation
seeds), optionally applies a random dihedral isometry per instance, builds ``rollouts``
plans per instance with distinct first moves, and takes one Adam step on
``-(R_i - mean_i R) · log π(plan_i)`` (R = eq. 4 / V, computed in torch; the first move's
log-probability is included, an approximation for the without-replacement first draws).

A step's randomness depends only on ``(seed, step)``, so a resumed run continues exactly as an
uninterrupted one would. The run directory holds ``resume.pt`` (model + optimizer + step),
``last.pt``, ``checkpoint.pt`` (the best on validation so far), ``metrics.csv``,
``validation.csv``, ``curve.png`` and ``config.toml``.
"""

from __future__ import annotations

import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mrta_opt.errors import InputError
from mrta_opt.evaluator import objective
from mrta_opt.generate import generate
from mrta_opt.instance import Instance
from mrta_opt.io import write_atomic, write_json
from learned import runfolder
from learned.checkpoint import torch_load
from learned.nco import checkpoint, clone
from learned.nco.config import NcoConfig
from learned.nco.features import encode
from learned.nco.model import param_groups
from learned.nco.rollout import make_batch, rollout
from learned.progress import Progress

TRAIN_SEED0 = 10**6
#: validation instances (seeds 100-102: disjoint from training and from the committed seeds 0-9)
VALIDATION = (("paper-static", 40, 8), ("uniform", 50, 10), ("clustered", 50, 10), ("limited-robots", 50, 6))
VALIDATION_SEED0 = 100
METRICS = ("step", "instances", "wall_s", "family", "n", "m", "k", "closed", "batch", "value", "loss",
           "instances_per_s", "accuracy", "epoch")


def validation_set(seeds: int = 3) -> list[Instance]:
    return [generate(f, n=n, m=m, seed=VALIDATION_SEED0 + s) for f, n, m in VALIDATION for s in range(seeds)]


def _reference(out: Path, insts: list[Instance], iterations: int = 1000) -> dict[str, list[float]]:
    """The ``greedy`` solver's objective and PyVRP's (a deterministic budget of ``iterations``,
    as the labels' teacher; none when 0) on the validation set, cached in the run directory (a
    cache without PyVRP's, or with another budget, is completed)."""
    path = out / "validation_reference.json"
    names = [i.name for i in insts]
    ref: dict = {}
    if path.is_file():
        ref = json.loads(path.read_text())
        if ref.get("names") != names:
            ref = {}
    from mrta_opt.solvers.run import solve
    if "greedy" not in ref:
        ref["greedy"] = [float(solve("greedy", i, time_limit=30.0, seed=0)[0].objective) for i in insts]
    if iterations and (ref.get("pyvrp_iterations") != iterations or "pyvrp" not in ref):
        ref["pyvrp"] = [float(solve("pyvrp", i, time_limit=120.0, seed=0,
                                    params={"max_iterations": iterations})[0].objective) for i in insts]
        ref["pyvrp_iterations"] = iterations
    write_json(path, {"names": names, **{k: v for k, v in ref.items() if k != "names"}})
    return ref


def device_of(name: str) -> torch.device:
    """The torch device of a config's ``device`` ("auto": cuda when available)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise InputError("device", "cuda asked for, but torch sees no GPU")
    return torch.device(name)


def draw(cfg: NcoConfig, step: int) -> tuple[list[Instance], dict[str, Any]]:
    """The instances of training step ``step`` (deterministic in (seed, step))."""
    rng = np.random.default_rng([cfg.seed, step])
    family = cfg.families[int(rng.integers(len(cfg.families)))]
    n = int(rng.integers(cfg.n_tasks[0], cfg.n_tasks[1] + 1))
    ratio = float(rng.uniform(2.5, 8.0))
    m = int(np.clip(round(n / ratio), cfg.n_robots[0], cfg.n_robots[1]))
    k = int(cfg.k_values[int(rng.integers(len(cfg.k_values)))])
    closed = bool(rng.random() < cfg.closed_share)
    batch = int(np.clip(cfg.batch_cells // (cfg.rollouts * n * m), min(cfg.min_batch, cfg.max_batch), cfg.max_batch))
    base = TRAIN_SEED0 + (cfg.seed * 10**7 + step) * cfg.max_batch
    insts = [generate(family, n=n, m=m, k=k, seed=base + i) for i in range(batch)]
    if closed:
        insts = [i.replace(return_to_start=True) for i in insts]
    transforms = rng.integers(8, size=batch).tolist() if cfg.augment else [0] * batch
    deployed: list[Any] = [None] * batch
    if cfg.residual_share > 0:  # drawn after everything above, so residual_share = 0 runs are unchanged
        for b in range(batch):
            if rng.random() < cfg.residual_share:
                insts[b], deployed[b] = _as_residual(insts[b], rng)
    return insts, {"family": family, "n": n, "m": m, "k": k, "closed": int(closed), "batch": batch,
                   "transforms": transforms, "deployed": deployed}


def _as_residual(inst: Instance, rng: np.random.Generator) -> tuple[Instance, np.ndarray]:
    """A dynamic round's look: about a third of the robots deployed, having paid their
    activation cost and used part of their capacity."""
    dep = rng.random(inst.m) < 0.35
    left = np.where(dep[:, None], rng.uniform(0.2, 1.0, size=(inst.m, 1)), 1.0)
    return inst.replace(activation_cost=np.where(dep, 0.0, inst.activation_cost),
                        capacity=inst.capacity * left), dep.astype(float)


def greedy_objectives(model, insts: list[Instance], device: torch.device | str = "cpu") -> list[float]:
    """Objective (by the evaluator) of the model's greedy plan for each instance."""
    vals = []
    with torch.no_grad():
        for inst in insts:
            out = rollout(model, make_batch([encode(inst)]).to(device), 1, greedy=True, distinct_first=False)
            vals.append(objective(inst, out.routes(0, 0, inst.m)))
    return vals


#: the run's CSV logs, keyed by their first column
LOGS = ("metrics.csv", "validation.csv")
VALIDATION_FIELDS = ("step", "instances", "wall_s", "objective", "greedy_solver", "gap_to_greedy_pct",
                     "median_gap_pct", "pyvrp", "gap_to_pyvrp_pct", "median_gap_to_pyvrp_pct", "holdout_loss",
                     "holdout_accuracy")


def _rows(path: Path, upto: int | None = None) -> list[dict[str, str]]:
    """The complete rows of a log (``step <= upto``); a cut-off last row is left out."""
    return runfolder.read_rows(path, "step", None if upto is None else upto + 1)


def _truncate_csv(path: Path, step: int) -> None:
    runfolder.truncate_rows(path, "step", step)


def _append_csv(path: Path, fields: tuple[str, ...], row: dict[str, Any]) -> None:
    runfolder.append_row(path, fields, row)


def _same_network(saved: NcoConfig, cfg: NcoConfig, where: str) -> None:
    for key in ("dim", "layers", "heads", "ff"):
        if getattr(saved, key) != getattr(cfg, key):
            raise InputError(f"{where}:config.{key}", f"run has {getattr(saved, key)}, config says {getattr(cfg, key)}")


def train(cfg: NcoConfig, out: str | Path, *, resume: bool = False, progress: bool = True,
          max_wall_s: float | None = None, log=print, config_path: str | Path | None = None,
          stop: runfolder.StopRequest | None = None) -> dict[str, Any]:
    """Train (or continue) the run in ``out``; returns a summary. ``config_path``: the TOML the
    config came from (never overwritten by the run's ``config.toml``); ``stop``: as
    :func:`learned.train.train` (the resume state is written at the step it stops after)."""
    out = Path(out)
    if not resume:
        runfolder.check_fresh(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    dev = device_of(cfg.device)
    model = checkpoint.build(cfg, seed=cfg.seed)
    if cfg.init and not resume:
        _, start_from, _ = checkpoint.load(cfg.init)
        _same_network(checkpoint.config_of(cfg.init), cfg, cfg.init)
        model.load_state_dict(start_from.state_dict())
        log(f"weights from {cfg.init}")
    model.to(dev)
    opt = torch.optim.Adam(param_groups(model, cfg.lr, cfg.scalar_lr))
    step, wall, seen, best = 0, 0.0, 0, float("-inf")
    if resume and not (out / "resume.pt").is_file() and (out / "last.pt").is_file():
        # a warm restart from the last weights alone (what the repository keeps of a run: its
        # resume.pt with Adam's moments is over the size budget); the optimizer starts afresh
        saved, last, data = checkpoint.load(out / "last.pt")
        _same_network(saved, cfg, str(out / "last.pt"))
        model.load_state_dict(last.state_dict())
        step = data["step"]
        rows = _rows(out / "metrics.csv", step)
        wall, seen = (float(rows[-1]["wall_s"]), int(rows[-1]["instances"])) if rows else (0.0, 0)
        vrows = _rows(out / "validation.csv", step)
        ref = [abs(float(r["greedy_solver"])) for r in vrows]
        best = max((float(r["objective"]) / g for r, g in zip(vrows, ref) if g), default=float("-inf"))
        for name in LOGS:
            _truncate_csv(out / name, step)
        log(f"warm restart from {out / 'last.pt'} at step {step} (no resume.pt: fresh optimizer state)")
    elif resume:
        state = _read_resume(out / "resume.pt", cfg)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        for group, lr in zip(opt.param_groups, (cfg.lr, cfg.scalar_lr)):  # the config's rates, not the saved ones
            group["lr"] = lr
        step, wall, seen, best = state["step"], state["wall_s"], state["instances"], state["best"]
        for name in LOGS:  # rows logged after the resume point are redone, a cut-off last row dropped
            _truncate_csv(out / name, step)
    if not runfolder.keep_input(out / "config.toml", config_path):  # (--config DIR/config.toml -o DIR)
        write_atomic(out / "config.toml", _toml(cfg))
    val = validation_set(cfg.validation_seeds)
    refs = _reference(out, val, cfg.validation_pyvrp_iterations)
    ref, ref_pyvrp = refs["greedy"], refs.get("pyvrp") if cfg.validation_pyvrp_iterations else None
    labels: clone.Data | None = None
    if cfg.objective == "clone":
        labels = clone.Data(clone.read(cfg.labels), cfg.label_holdout, cfg.clone_batch, cfg.seed)
        log(f"{len(labels.train)} training labels, {len(labels.holdout)} held out, "
            f"{labels.batches_per_epoch()} steps per epoch")
    t0 = time.perf_counter() - wall
    start = step
    bar = Progress(cfg.steps, step, unit="step", label="mrta train nco", enabled=progress)
    interrupted = None
    while step < cfg.steps:
        if max_wall_s is not None and time.perf_counter() - t0 - wall >= max_wall_s and step > start:
            break
        model.train()
        ts = time.perf_counter()
        if labels is not None:
            encs, plans, info = clone.step_rows(cfg, labels, step)
            forced = clone.teacher_forced(model, encs, plans, dev)
            accuracy: float | str = round(forced.accuracy, 4)
            loss, value = forced.loss, float(forced.value.mean())
        else:
            insts, info = draw(cfg, step)
            batch = make_batch([encode(i, transform=t, deployed=d)
                                for i, t, d in zip(insts, info["transforms"], info["deployed"])]).to(dev)
            gen = torch.Generator(device=dev).manual_seed(int(cfg.seed) * 1_000_003 + step)
            res = rollout(model, batch, cfg.rollouts, generator=gen)
            adv = res.value - res.value.mean(dim=1, keepdim=True)
            loss = -(adv.detach() * res.logp).mean()
            value, accuracy = float(res.value.mean()), ""
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        opt.step()
        step += 1
        seen += int(info["batch"])
        dt = time.perf_counter() - ts
        _append_csv(out / "metrics.csv", METRICS, {
            **info, "step": step, "instances": seen, "wall_s": round(time.perf_counter() - t0, 2),
            "value": round(value, 5), "loss": round(float(loss.detach()), 6),
            "instances_per_s": round(int(info["batch"]) / dt, 2), "accuracy": accuracy})
        shown = {"loss": round(float(loss.detach()), 3)} if labels is not None else {"value": round(value, 3)}
        bar.update(1, **shown)
        if step % cfg.eval_every == 0 or step == cfg.steps:
            model.eval()
            vals = greedy_objectives(model, val, dev)
            gaps = [100.0 * (r - v) / abs(r) if r else 0.0 for v, r in zip(vals, ref)]
            pgaps = [100.0 * (r - v) / abs(r) if r else 0.0 for v, r in zip(vals, ref_pyvrp or [])] or [float("nan")]
            held = clone.holdout_metrics(model, labels.holdout, dev) if labels is not None and labels.holdout else {}
            score = float(np.mean(vals) / np.mean(np.abs(ref)))
            _append_csv(out / "validation.csv", VALIDATION_FIELDS,
                        {"step": step, "instances": seen, "wall_s": round(time.perf_counter() - t0, 1),
                         "objective": round(float(np.mean(vals)), 3), "greedy_solver": round(float(np.mean(ref)), 3),
                         "gap_to_greedy_pct": round(float(np.mean(gaps)), 3),
                         "median_gap_pct": round(float(np.median(gaps)), 3),
                         "pyvrp": round(float(np.mean(ref_pyvrp)), 3) if ref_pyvrp else "",
                         "gap_to_pyvrp_pct": round(float(np.mean(pgaps)), 3) if ref_pyvrp else "",
                         "median_gap_to_pyvrp_pct": round(float(np.median(pgaps)), 3) if ref_pyvrp else "",
                         **{k: round(v, 5) for k, v in held.items()}})
            if score > best:
                best = score
                checkpoint.save(out / "checkpoint.pt", cfg, model, step,
                                {"validation": {"step": step, "objective": float(np.mean(vals)),
                                                "gap_to_greedy_pct": float(np.mean(gaps)),
                                                "median_gap_to_pyvrp_pct": float(np.median(pgaps))}})
            _curve(out)
            log(f"step {step}: validation objective {np.mean(vals):.2f} (greedy solver {np.mean(ref):.2f}, "
                f"mean gap {np.mean(gaps):+.2f} %; median gap to PyVRP {np.median(pgaps):.2f} %)"
                + (f", held-out labels: loss {held['holdout_loss']:.3f}, accuracy {held['holdout_accuracy']:.3f}"
                   if held else "") + f", {seen} instances, {time.perf_counter() - t0:.0f} s")
        if step % cfg.checkpoint_every == 0 or step == cfg.steps:
            _save_resume(out, cfg, model, opt, step, time.perf_counter() - t0, seen, best)
        if stop and step < cfg.steps:  # the resume state below is this step's (its draws depend on (seed, step) only)
            interrupted = stop.name
            break
    _save_resume(out, cfg, model, opt, step, time.perf_counter() - t0, seen, best)
    bar.close()
    return {"steps": step, "started_at": start, "instances": seen, "wall_s": time.perf_counter() - t0,
            "best_validation": best, "interrupted": interrupted}


def _save_resume(out: Path, cfg: NcoConfig, model, opt, step: int, wall: float, seen: int, best: float) -> None:
    buf = io.BytesIO()
    torch.save({"format": checkpoint.FORMAT + "+resume", "config": cfg.to_dict(), "step": step,
                "wall_s": float(wall), "instances": seen, "best": float(best), "model": model.state_dict(),
                "optimizer": opt.state_dict()}, buf)
    write_atomic(out / "resume.pt", buf.getvalue())
    checkpoint.save(out / "last.pt", cfg, model, step)


def _read_resume(path: Path, cfg: NcoConfig) -> dict[str, Any]:
    if not path.is_file():
        raise InputError("--resume", f"{path} not found")
    try:
        state = torch_load(path)
    except Exception as exc:  # noqa: BLE001 -- any unreadable file is one line
        raise InputError(str(path), f"not a readable resume file ({type(exc).__name__})") from None
    if not isinstance(state, dict) or state.get("format") != checkpoint.FORMAT + "+resume":
        raise InputError(str(path), "not an nco resume file")
    saved = NcoConfig.from_dict(state.get("config", {}), source=f"{path}:config")
    _same_network(saved, cfg, str(path))
    # shapes and finiteness checked through the checkpoint loader's rules
    probe = checkpoint.build(cfg)
    for key, t in probe.state_dict().items():
        v = state.get("model", {}).get(key)
        if not isinstance(v, torch.Tensor) or tuple(v.shape) != tuple(t.shape):
            raise InputError(f"{path}:model.{key}", "missing or of the wrong shape")
    return state


def _toml(cfg: NcoConfig) -> str:
    lines = []
    for k, v in cfg.to_dict().items():
        lines.append(f"{k} = {json.dumps(v)}")
    return "\n".join(lines) + "\n"


def _curve(out: Path) -> None:
    """``curve.png``: training value and the validation gap to the greedy solver, against instances seen."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, vrows = _rows(out / "metrics.csv"), _rows(out / "validation.csv")
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.array([float(r["instances"]) for r in rows])
    key = "accuracy" if rows and rows[-1].get("accuracy") else "value"
    y = np.array([float(r[key]) for r in rows])
    w = max(1, len(y) // 50)
    if len(y) >= w:
        a.plot(x[w - 1:], np.convolve(y, np.ones(w) / w, mode="valid"))
    a.set(xlabel="training instances seen",
          ylabel="label-move accuracy" if key == "accuracy" else "mean rollout value (eq. 4 / V)",
          title="nco training (moving mean)")
    if vrows:
        xs = [float(r["instances"]) for r in vrows]
        b.plot(xs, [float(r["gap_to_greedy_pct"]) for r in vrows], marker=".", label="mean gap to the greedy solver")
        pv = [(x, float(r["median_gap_to_pyvrp_pct"])) for x, r in zip(xs, vrows) if r.get("median_gap_to_pyvrp_pct")]
        if pv:
            b.plot(*zip(*pv), marker=".", label="median gap to PyVRP")
        b.axhline(0.0, color="grey", lw=0.8)
        b.legend(fontsize=8)
    b.set(xlabel="training instances seen", ylabel="gap (%)",
          title="nco validation: greedy decode on the held-out instances")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(out / "curve.png", buf.getvalue())


def cli_train(*, config: str, out: str, resume: bool, steps: int | None, seed: int | None, progress: bool,
              command: str, overrides: dict[str, Any] | None = None, guard: bool = False) -> str | tuple[str, int]:
    """``mrta train`` for ``method = "nco"`` configs (entry point ``nco`` of the
    ``mrta_opt.trainers`` group); ``--episodes`` sets the step count. Returns the summary line,
    or ``(line, exit status)`` when a signal stopped the run (``overrides``, ``guard``: as
    :func:`learned.train.cli_train`; a ``--resume`` needs resume.pt or last.pt either way)."""
    cfg = NcoConfig.from_toml(config)
    if overrides:
        cfg = NcoConfig.from_dict({**cfg.to_dict(), **overrides}, source="--set")
    flags = {k: v for k, v in (("steps", steps), ("seed", seed)) if v is not None}
    if flags:
        cfg = NcoConfig.from_dict({**cfg.to_dict(), **flags}, source="--episodes/--seed")
    if resume:
        runfolder.check_resumable(Path(out), alternatives=("last.pt",))
    with runfolder.StopRequest(enabled=guard) as stop:
        res = train(cfg, out, resume=resume, progress=progress, config_path=config, stop=stop)
    if res["interrupted"]:
        return runfolder.interrupted_line(stop, "step", res["steps"], Path(out)), stop.exit_status
    best = Path(out) / "checkpoint.pt"
    where = best if best.is_file() else f"{Path(out) / 'last.pt'} (no checkpoint.pt: no validation has run yet)"
    return (f"trained {res['steps'] - res['started_at']} steps ({res['started_at']} -> {res['steps']}), "
            f"{res['instances']} instances in {res['wall_s']:.0f}s -> {where}")
