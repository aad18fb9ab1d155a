# The same lint and type gates as CI (.ci/run), run from the project's own .venv through make:
# local hooks, so nothing is downloaded at commit time. Enable with `pre-commit install`.
repos:
  - repo: local
    hooks:
      - id: lint
        name: make lint (ruff check, ruff format --check)
        entry: make lint
        language: system
        pass_filenames: false
        types_or: [python, pyi, toml]
      - id: typecheck
        name: make typecheck (mypy)
        entry: make typecheck
        language: system
        pass_filenames: false
        types_or: [python, pyi, toml]
