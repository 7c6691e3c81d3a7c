# pre-commit (https://pre-commit.com): the checks .ci/run makes, before each commit.
#   .venv/bin/python -m pip install pre-commit && .venv/bin/pre-commit install
# The hooks are the venv's own ruff and mypy (from the "test" extra), so they are the versions
# CI uses and need no download. Run them on everything with: pre-commit run --all-files
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy-core
        name: mypy (stewart_gui/core)
        entry: mypy
        language: system
        pass_filenames: false
        files: ^stewart_gui/core/.*\.py$
