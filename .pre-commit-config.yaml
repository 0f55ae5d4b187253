# The checks .ci/run makes before the tests, with the tools of the environment
# (pip install -e '.[test]'): `pre-commit install`, then they run on every commit.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check
        language: system
        types: [python]
      - id: mypy
        name: mypy (app/ and hilare_core/, configured in pyproject.toml)
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
