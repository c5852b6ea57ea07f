"""notebooks: chapters -> notebooks/<slug>.ipynb with jupytext (the notebook is a build artifact).

Region cells of the chapter's plain files become code cells; regions of derived (exercise)
files would redefine the chapter's code if run in order, so they become markdown listings.
"""

import sys
from pathlib import Path

import jupytext
import nbformat

from tools.tangle import load_chapters
from tools.writer import Transaction


def notebook_text(chapter) -> str:
    notebook = jupytext.read(chapter.path, fmt="myst")
    derived = {name for name, decl in chapter.files.items() if decl.base is not None}
    for index, cell in enumerate(notebook.cells):
        region = str(cell.metadata.get("region", ""))
        if cell.cell_type == "code" and region.split("#")[0] in derived:
            listing = f"**{region}** (exercise file, not run here):\n\n```python\n{cell.source}\n```"
            notebook.cells[index] = nbformat.v4.new_markdown_cell(listing, metadata=dict(cell.metadata))
    for index, cell in enumerate(notebook.cells):
        cell["id"] = f"cell-{index}"  # nbformat's ids are random; fixed ones keep --check meaningful
    return jupytext.writes(notebook, fmt="ipynb")


def notebooks(root: Path, check: bool = False) -> int:
    transaction = Transaction(root)
    for chapter in load_chapters(root):
        if chapter.slug and chapter.regions:
            transaction.write(Path("notebooks") / f"{chapter.slug}.ipynb", notebook_text(chapter))
    changed = transaction.changes()
    if check:
        for path in changed:
            print(f"would change: {path.relative_to(root).as_posix()}", file=sys.stderr)
        return 1 if changed else 0
    for path in transaction.commit():
        print(f"wrote: {path.relative_to(root).as_posix()}")
    return 0
