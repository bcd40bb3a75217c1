# Developer hooks: `pre-commit install` once, then they run on every commit (`pre-commit run -a` by hand).
# Local hooks run the tools pinned in the [dev] extra, so no hook repository is fetched.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff (lint)
        entry: ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff (format)
        entry: ruff format
        language: system
        types: [python]
      - id: codespell
        name: codespell (spelling)
        entry: codespell
        language: system
        types_or: [python, markdown, yaml]
      - id: mypy
        name: mypy (typed public surface)
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
        files: ^uadlib/
