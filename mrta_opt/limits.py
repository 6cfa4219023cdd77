"""Size limits on inputs, in one place: what a file read, an instance load and the generator
accept. They keep a typo or a hostile file (``mrta solve /dev/zero``, 10⁶ tasks) from running
the machine out of memory; each is refused with one line naming it.

- ``MAX_INPUT_BYTES``: the largest JSON (or VRPLIB) file read, 256 MiB by default; the
  environment variable ``MRTA_MAX_INPUT_BYTES`` (a byte count) overrides it.
- ``MAX_TASKS``, ``MAX_ROBOTS``, ``MAX_RESOURCES``: the largest n, m and K of an instance.
  At the limit the (n + m + 1)² leg matrices the solvers build take about 1 GB each.
"""

from __future__ import annotations

import os

from mrta_opt.errors import InputError

MAX_TASKS = 10_000
MAX_ROBOTS = 1_000
MAX_RESOURCES = 64
#: Default cap on one input file's size, in bytes.
DEFAULT_MAX_INPUT_BYTES = 256 * 2**20
ENV_MAX_INPUT_BYTES = "MRTA_MAX_INPUT_BYTES"


def max_input_bytes() -> int:
    """The input-file size cap: ``MRTA_MAX_INPUT_BYTES`` if set, else 256 MiB."""
    text = os.environ.get(ENV_MAX_INPUT_BYTES, "").strip()
    if not text:
        return DEFAULT_MAX_INPUT_BYTES
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise InputError(ENV_MAX_INPUT_BYTES, f"expected a positive number of bytes, got {text!r}"[:200])
    return value


def size_text(nbytes: int) -> str:
    return f"{nbytes / 2**20:g} MiB" if nbytes >= 2**20 else f"{nbytes} bytes"


def check_size(n: int, m: int, k: int, where: str = "") -> None:
    """InputError when an instance has more tasks, robots or resources than the limits."""
    for field, count, limit in (("tasks", n, MAX_TASKS), ("robots", m, MAX_ROBOTS), ("resources", k, MAX_RESOURCES)):
        if count > limit:
            raise InputError(f"{where}{field}", f"{count} {field}, more than the limit of {limit} (mrta_opt/limits.py)")
