"""The README says only what is true of the checkout: its Python blocks run, and the commands, flags, scripts,
presets, scene keys, API names and links it names exist.

Guards against documentation that drifts from the code: a renamed function or command, a dropped flag or
preset, a moved document, or a wrong claim in an ``assert`` of the README fails here. The README is for
users, so it also stays short (at most :data:`MAX_LINES` lines; the rest lives under docs/).
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from functools import cache
from pathlib import Path

import pytest


def repository_root() -> Path:
    """The checkout root: the nearest parent holding pyproject.toml (robust to where this file lives)."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "pyproject.toml").is_file():
            return parent
    raise RuntimeError(f"no pyproject.toml above {here}")


ROOT = repository_root()
README = ROOT / "README.md"
#: The README is the users' entry page; everything longer belongs in docs/.
MAX_LINES = 300


def text() -> str:
    return README.read_text(encoding="utf-8")


def section(title: str) -> str:
    """The body of the ``## title`` section."""
    parts = text().split(f"\n## {title}\n", 1)
    assert len(parts) == 2, f"README has no section '## {title}'"
    return parts[1].split("\n## ", 1)[0]


def fenced(body: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", body, flags=re.S)


def code_spans(body: str) -> list[str]:
    """Inline code spans outside fenced blocks (a table cell's ``\\|`` is a literal ``|``)."""
    prose = re.sub(r"```.*?```", "", body, flags=re.S)
    return [s.replace("\\|", "|") for s in re.findall(r"`([^`\n]+)`", prose)]


# -- the Python API ---------------------------------------------------------------------------------------

def test_readme_python_api_blocks_run(tmp_path, monkeypatch, capsys):
    blocks = fenced(section("Python API"), "python")
    assert len(blocks) >= 4
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md python block {i + 1}", "exec"), namespace)
    out = capsys.readouterr().out
    assert "True" in out and "allowed: 0 < m <= 20" in out
    assert list(tmp_path.iterdir()) == []  # only the block with out= writes, and it writes to a temp dir


def test_the_api_names_listed_are_the_public_api():
    import elastowear as ew

    sentence = section("Python API").split("\n\n", 1)[0]
    listed = set(re.findall(r"`(\w+)`", sentence.split(" gives ", 1)[1]))
    assert listed == set(ew.__all__)
    for name in re.findall(r"\bew\.(\w+)", text()):
        assert name in ew.__all__, f"README names ew.{name}, which elastowear does not export"


# -- the command line -------------------------------------------------------------------------------------

@cache
def subcommands() -> frozenset[str]:
    from elastowear.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    return frozenset(str(name) for name in (sub.choices or ()))


@cache
def flags_of(command: str) -> frozenset[str]:
    """The options ``elastowear COMMAND --help`` lists (each command parses its own)."""
    proc = subprocess.run([sys.executable, "-m", "elastowear", command, "--help"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return frozenset(re.findall(r"(?<![\w-])--[a-z][a-z-]*", proc.stdout))


def command_lines() -> list[str]:
    """Every ``elastowear ...`` invocation the README shows: code spans and lines of its shell blocks."""
    body = text()
    lines = [s for s in code_spans(body) if s.startswith("elastowear ")]
    for block in fenced(body, "bash"):
        for line in block.splitlines():
            for part in line.split("&&"):
                part = part.strip()
                if part.startswith("elastowear "):
                    lines.append(part)
    return lines


def test_every_command_and_flag_the_readme_shows_exists():
    lines = command_lines()
    named = {line.split()[1] for line in lines if re.fullmatch(r"[a-z][a-z-]*", line.split()[1])}
    assert {"run", "presets", "show-preset", "fem", "validate", "bench", "sweep"} <= named  # all documented
    for line in lines:
        command = line.split()[1]
        if not re.fullmatch(r"[a-z][a-z-]*", command):  # a placeholder such as COMMAND
            continue
        assert command in subcommands(), f"README shows `{line}`: no command {command!r}"
        for flag in re.findall(r"(?<![\w-])--[a-z][a-z-]*", line):
            assert flag == "--help" or flag in flags_of(command), f"README shows `{line}`: no option {flag}"


def test_the_scripts_and_files_the_readme_names_exist():
    body = text()
    paths = set(re.findall(r"(?<![\w/.$])((?:examples|benchmarks|tests|tools|docs|\.ci)/[\w./-]*\w)", body))
    assert paths, "README names no file of the checkout"
    for path in sorted(paths):
        assert (ROOT / path).exists(), f"README names {path}, which does not exist"
    for module in re.findall(r"python -m ((?!elastowear|pytest|pip|venv)[\w.]+)", body):
        spec = module.replace(".", "/")
        assert (ROOT / f"{spec}.py").is_file() or (ROOT / spec / "__main__.py").is_file(), module


def test_the_two_quick_start_commands_are_kept():
    body = section("Quick start")
    run_command = ("python3 -m venv .venv && . .venv/bin/activate && python -m pip install -e . "
                   "&& elastowear run")
    assert run_command in body
    test_command = ('python3 -m venv .venv && . .venv/bin/activate && python -m pip install -e ".[test]" '
                    "&& python -m pytest -q")
    assert test_command in body
    assert test_command in (ROOT / ".ci" / "run").read_text(encoding="utf-8")  # CI runs what users are told


# -- presets and scene keys -------------------------------------------------------------------------------

def preset_patterns() -> list[str]:
    """The names in the first column of the presets table (``…`` stands for any part of a name)."""
    rows = [line for line in section("Presets").splitlines() if line.startswith("| `")]
    return [name for row in rows for name in re.findall(r"`([^`]+)`", row.split("|")[1])]


def test_the_presets_named_exist_and_the_table_covers_every_preset():
    import elastowear as ew

    names = ew.presets()
    patterns = preset_patterns()
    assert len(patterns) >= 10
    regexes = []
    for pattern in patterns:
        assert len(pattern.replace("…", "")) >= 4, f"{pattern!r} is too loose to name presets"
        regex = re.compile("^" + ".*".join(map(re.escape, pattern.split("…"))) + "$")
        matches = [n for n in names if regex.match(n)]
        assert matches, f"README's presets table names {pattern!r}, which matches no preset"
        if "…" not in pattern:
            assert pattern in names
        regexes.append(regex)
    missing = [n for n in names if not any(r.match(n) for r in regexes)]
    assert not missing, f"presets the README's table does not cover: {missing}"
    default = section("Presets")
    assert "`fig2` (default)" in default


def scene_fields() -> dict[str, frozenset[str]]:
    """Section -> keys of the scene model (the sections that are tables)."""
    from elastowear import Scene

    out = {}
    for name, field in Scene.model_fields.items():
        sub = getattr(field.annotation, "model_fields", None)
        if sub is not None:
            out[name] = frozenset(sub)
    return out


def test_the_annotated_scene_is_a_valid_scene():
    import elastowear as ew

    (block,) = fenced(section("A scene"), "toml")
    data = tomllib.loads(block)
    assert {"material", "asperities", "sliding", "mesh", "wear", "output"} <= set(data)
    scene = ew.load_scene(data)  # unknown keys, wrong types and out-of-range values raise SceneError
    assert scene.material.c == data["material"]["c"]


def test_every_scene_key_the_readme_names_is_real():
    fields = scene_fields()
    named = re.findall(rf"(?<![\w.])({'|'.join(fields)})\.(\w+)", text())
    assert len(named) >= 5
    for sec, key in named:
        assert key in fields[sec], f"README names the scene key {sec}.{key}, which the scene model lacks"


# -- size and links ---------------------------------------------------------------------------------------

def test_the_readme_is_at_most_300_lines():
    n = len(text().splitlines())
    assert n <= MAX_LINES, f"README.md has {n} lines; at most {MAX_LINES} (move detail to docs/)"


@pytest.mark.parametrize("doc", ["README.md", "CONTRIBUTING.md", "CHANGELOG.md", "docs/validation.md",
                                 "docs/performance.md", "docs/architecture.md", "docs/testing.md",
                                 "docs/sweeps.md", "docs/scene-reference.md", "docs/outputs.md"])
def test_every_relative_link_resolves(doc: str):
    path = ROOT / doc
    links = re.findall(r"\]\(([^)\s]+)\)", path.read_text(encoding="utf-8"))
    local = [t.split("#", 1)[0] for t in links if not re.match(r"[a-z]+:", t) and not t.startswith("#")]
    if doc == "README.md":
        assert any(t.startswith("docs/") for t in local), "README links to no document under docs/"
    for target in local:
        assert (path.parent / target).exists(), f"{doc} links to {target}, which does not exist"
