# Hooks run on the staged files at `git commit` (install once: `pip install pre-commit && pre-commit install`;
# all files: `pre-commit run --all-files`). rev pins the ruff of the development environment, so that the hooks
# and `.ci/run`'s `ruff check .` agree; raise it with that ruff. Settings: pyproject.toml, [tool.ruff].
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff-check
      # formatting only for the packages written in ruff's format; the older modules keep their hand layout,
      # whose exact text tools/faults.py patches
      - id: ruff-format
        files: ^(bem/layer|bem/surface|elastowear/topography)/
