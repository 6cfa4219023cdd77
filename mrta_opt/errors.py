"""The one error type for bad input: its message names the offending field."""


class InputError(ValueError):
    """Invalid instance, solution, scenario or argument.

    The message starts with the field path, e.g. ``tasks[3].demand: expected 3 values, got 2``,
    so the CLI can print it as one line and exit with status 2.
    """

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}" if field else problem)
