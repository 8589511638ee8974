"""Tracked text states rules and their reasons, never the work log that produced them.

A comment, docstring or document that cites a tracker number or a numbered work period is unreadable to
anyone without that tracker or log, and it goes stale the moment the code changes. This test lists the
tracked files (``git ls-files``) and fails naming ``file:line`` and the offending words for each such
reference: a numbered issue, session, task, stop or round, a ``#N`` tracker reference, a commit hash
cited as "the code before", or a placeholder left for a later fill-in. Measurements belong in
docs/performance.md (with the command that reproduces them), decisions in its design-decisions table.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

#: Work-log and tracker numbering; each pattern is one kind of reference (case-insensitive).
PATTERNS: dict[str, re.Pattern[str]] = {
    "tracker issue number": re.compile(r"\bissues?\s+#?\d+(?:\s*[/,&]\s*#?\d+)*\b", re.I),
    "work-session number": re.compile(r"\bsessions?\s+\d+\b", re.I),
    "task number": re.compile(r"\btasks?\s+\d+[a-z]?\b", re.I),
    "work-stop number": re.compile(r"\bstops?\s+\d+\b", re.I),
    "work-round number": re.compile(
        r"\bround\s+(?:\d+|one|two|three|four|five|six|seven|eight|nine|ten)\b", re.I),
    "pull-request number": re.compile(r"\b(?:PR|pull request)\s*#?\d+\b", re.I),
    "#N tracker reference": re.compile(r"(?<![\w&#/])#\d+\b(?!\w|\.\d)"),
    "commit cited as history": re.compile(r"\b(?:commit|main at)\s+[0-9a-f]{7,40}\b", re.I),
    "placeholder for a later fill-in": re.compile(r"\(\s*to be (?:filled|written|added|done)[^)]*\)", re.I),
}

#: File kinds scanned: text that readers take as the project's statement of what is true.
SUFFIXES = (".py", ".md", ".toml", ".cfg", ".txt")
EXTRA = (".ci/run",)


def repository_root() -> Path:
    """The checkout root: the nearest parent holding pyproject.toml (robust to where this file lives)."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "pyproject.toml").is_file():
            return parent
    raise RuntimeError(f"no pyproject.toml above {here}")


ROOT = repository_root()


def tracked_files() -> list[str] | None:
    """Tracked paths to scan (relative to the root), or ``None`` outside a git checkout."""
    if shutil.which("git") is None:
        return None
    proc = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True, text=True)
    if proc.returncode != 0:
        return None
    paths = [p for p in proc.stdout.split("\0") if p]
    return sorted(p for p in paths if (p.endswith(SUFFIXES) or p in EXTRA) and (ROOT / p).is_file())


def offences(text: str) -> list[tuple[int, str, str]]:
    """``(line number, kind, matched words)`` for every work-log or tracker reference in ``text``."""
    found = []
    for number, line in enumerate(text.splitlines(), start=1):
        for kind, pattern in PATTERNS.items():
            for match in pattern.finditer(line):
                found.append((number, kind, match.group(0)))
    return found


FILES = tracked_files()


def test_the_tracked_files_can_be_listed():
    """Outside a git checkout the scan is skipped, except in CI, where a missing checkout is an error."""
    if FILES is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true but `git ls-files` does not list {ROOT}: the history scan cannot run")
        pytest.skip(f"{ROOT} is not a git checkout (or git is missing): nothing to scan")
    assert any(p.endswith(".py") for p in FILES) and "README.md" in FILES


@pytest.mark.parametrize("path", FILES or [], ids=str)
def test_no_work_log_or_tracker_numbers(path: str):
    text = (ROOT / path).read_text(encoding="utf-8", errors="replace")
    found = offences(text)
    assert not found, "work-log or tracker references (state the rule and its reason instead):\n" + "\n".join(
        f"{path}:{line}: {kind}: {words!r}" for line, kind, words in found)


#: Each kind of reference, as a template (filled in at test time, so that this file itself stays clean).
CAUGHT = ["see issue {n} for the target", "Issues {n}/{m} widened it", "measured in Session {n}",
          "as in session {n}", "fixed in #{n}.", "task {n}c moved it", "stop {n}: merged",
          "Round {w} of the review", "({tbf})", "the code before (main at {sha})", "PR #{n}"]


@pytest.mark.parametrize("template", CAUGHT)
def test_each_kind_of_reference_is_caught(template: str):
    line = template.format(n=12, m=13, w="two", tbf="to be filled", sha="eac2cd2")
    assert offences(line), line
    assert not offences(template), template  # the unfilled template is clean: the number is what counts


@pytest.mark.parametrize(
    "line",
    ["PEP 562 lazy imports", "step 1 of the plan", "active-set rounds 5-8 change 670 cells",
     "colour '#1f77b4'", "{start = 0.3, stop = 3.0}", "# 1e-8 is the solver tolerance",
     "x = a[i]  # 2 cells beyond", "f'{n:#06x}'", "https://example.org/page#section-2",
     "the issue is rounding"],
)
def test_ordinary_text_is_not_flagged(line: str):
    assert not offences(line), offences(line)
