"""mkdocs hook: the notebooks (``notebooks/*.py``, jupytext percent scripts) as pages.

Each ``# %% [markdown]`` cell becomes Markdown (its comment marks stripped), each ``# %%``
cell a Python code block. Nothing is executed: the notebooks' own checks run in
``tests/test_notebooks.py``. The pages are generated as ``notebooks/<stem>.md``.
"""

from __future__ import annotations

import pathlib

from mkdocs.structure.files import File

ROOT = pathlib.Path(__file__).resolve().parents[2]


def cells(text: str):
    """``(kind, lines)`` of each cell, kind ``"markdown"`` or ``"code"``."""
    kind, lines, out = None, [], []
    for line in text.splitlines():
        if line.startswith("# %%"):
            if kind is not None:
                out.append((kind, lines))
            kind = "markdown" if "[markdown]" in line else "code"
            lines = []
        elif kind is None:
            if line.strip():  # text before the first cell marker is code
                kind, lines = "code", [line]
        else:
            lines.append(line)
    if kind is not None:
        out.append((kind, lines))
    return out


def to_markdown(path: pathlib.Path) -> str:
    parts = []
    for kind, lines in cells(path.read_text(encoding="utf-8")):
        while lines and not lines[-1].strip():
            lines = lines[:-1]
        while lines and not lines[0].strip():
            lines = lines[1:]
        if not lines:
            continue
        if kind == "markdown":
            text = [ln[2:] if ln.startswith("# ") else ln.lstrip("#") for ln in lines]
            # a display equation gets a paragraph of its own, or it would render inline
            text = [f"\n{t}\n" if t.lstrip().startswith("$$") else t for t in text]
            parts.append("\n".join(text))
        else:
            parts.append("```python\n" + "\n".join(lines) + "\n```")
    rel = path.relative_to(ROOT).as_posix()
    parts.append(
        f"*The script `{rel}` (a jupytext percent script): run it with `python {rel}`, or open "
        "it in Jupyter with jupytext. This page shows it, not run.*"
    )
    return "\n\n".join(parts) + "\n"


def on_files(files, config):
    for path in sorted((ROOT / "notebooks").glob("*.py")):
        files.append(File.generated(config, f"notebooks/{path.stem}.md", content=to_markdown(path)))
    return files
