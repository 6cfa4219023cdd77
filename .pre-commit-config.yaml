# pre-commit (https://pre-commit.com): `pre-commit install` once, then every `git commit` runs
# the two checks CI runs (.ci/run), with the tools of the project's own .venv (README set-up):
# local hooks, nothing downloaded. `pre-commit run --all-files` runs them by hand.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check (pyproject.toml [tool.ruff])
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check (pyproject.toml [tool.ruff.format]; `ruff format .` fixes it)
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (pyproject.toml [tool.mypy]; the whole configured tree, not just the staged files)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
