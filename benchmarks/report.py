"""The one way the benchmark scripts hand over their table: printed, and written atomically to ``--out``
when given (a killed benchmark never leaves half a table)."""

from __future__ import annotations

from pathlib import Path

from elastowear.output.files import write_text_atomic


def emit(text: str, out: str | Path | None) -> None:
    """Print ``text`` (a Markdown table or report) and, if ``out`` is given, write it there atomically."""
    text = text.rstrip("\n") + "\n"
    print(text, end="")
    if out:
        write_text_atomic(out, text)
