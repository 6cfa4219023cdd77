"""learned.kit.progress: a labelled bar on a terminal, heartbeat lines (no ``\\r`` frames) elsewhere."""

import io

from learned.kit.progress import Progress


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_heartbeat_lines_off_a_terminal():
    out, clock = io.StringIO(), Clock()
    p = Progress(100, 20, unit="episode", label="mrta train", stream=out, every_s=60, clock=clock)
    for _ in range(4):  # 10 episodes a step, 30 s a step
        clock.t += 30
        p.update(10, eval=312.44, skipped=None)
    p.close()
    lines = out.getvalue().splitlines()
    assert lines == [
        "mrta train: 40/100 episodes, 60 s elapsed, ~3 min left (eval 312.4)",
        "mrta train: 60/100 episodes, 2 min elapsed, ~2 min left (eval 312.4)",
    ]
    assert "\r" not in out.getvalue()


def test_labelled_bar_on_a_terminal_and_silence_when_disabled():
    term = Terminal()
    p = Progress(10, 0, unit="step", label="mrta train nco", stream=term)
    p.update(5, value=0.5)
    p.close()
    text = term.getvalue()
    assert "mrta train nco" in text and "step" in text and "value=0.5" in text
    quiet = Terminal()
    q = Progress(10, 0, stream=quiet, enabled=False)
    q.update(10)
    q.close()
    assert quiet.getvalue() == ""
    done = io.StringIO()
    Progress(10, 10, stream=done, every_s=0).update(0)  # nothing left to run: no line
    assert done.getvalue() == ""
