"""Helpers the parent-death test's subprocess imports (on PYTHONPATH): a queue whose work sleeps."""

import sys
import time


def sleepy(run, runs_dir):
    time.sleep(600)
    return {"ok": True, "key": run.key, "episodes": 0, "wall_s": 0.0, "train_wall_s": 0.0}


def main(runs_dir: str) -> None:
    from paper import budget as B, runs as R

    budget = B.TINY.replace(runs_dir=runs_dir)
    rs = [R.make_run(budget, "fig9", "global", s, family="paper-static") for s in (0, 1)]
    R.run_queue(rs, runs_dir, jobs=2, work=sleepy)


if __name__ == "__main__":
    main(sys.argv[1])
