"""The old path of :mod:`learned.three_layer.sequence.train` (moved in issue 22): a re-export."""

from learned.three_layer.sequence.train import *  # noqa: F403

if __name__ == "__main__":  # python -m learned.sequence.train (the old command)
    raise SystemExit(main())  # noqa: F405
