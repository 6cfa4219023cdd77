"""The old path of :mod:`learned.three_layer.sequence.evaluate` (moved in issue 22): a re-export."""

from learned.three_layer.sequence.evaluate import *  # noqa: F403

if __name__ == "__main__":  # python -m learned.sequence.evaluate (the old command)
    raise SystemExit(main())  # noqa: F405
