# pre-commit hooks: `pip install -e '.[dev]' && pre-commit install` once, then they run on
# every commit (`pre-commit run --all-files` runs them on the whole tree).
# Settings live in pyproject.toml ([tool.ruff], [tool.mypy]).
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7  # keep in step with the ruff of the [dev] extra
    hooks:
      - id: ruff
        args: [--fix]
      - id: ruff-format
  - repo: local
    hooks:
      # mypy in the project's own environment, so that it sees NumPy's and the other
      # dependencies' types (an isolated hook environment would not have them)
      - id: mypy
        name: mypy
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false  # checks the package as configured (files = ["src/edmd"])
