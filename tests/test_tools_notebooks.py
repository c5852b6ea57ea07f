"""notebooks: the generated notebook carries exactly the chapter's code, and --check catches drift."""

import shutil
from pathlib import Path

import nbformat

from tools.chapter import parse_chapter
from tools.cli import main
from tools.fingerprint import fingerprint

FIXTURE = Path(__file__).parent / "fixtures" / "minirepo"


def test_notebook_code_cells_are_the_plain_files_regions_and_check_catches_drift(tmp_path, capsys):
    repo = tmp_path / "repo"
    shutil.copytree(FIXTURE, repo)
    assert main(["--root", str(repo), "notebooks"]) == 0
    assert main(["--root", str(repo), "notebooks", "--check"]) == 0
    notebook = nbformat.read(repo / "notebooks" / "ch0-demo.ipynb", as_version=4)
    code = [(c.metadata["region"], fingerprint(c.source)) for c in notebook.cells if c.cell_type == "code"]
    chapter = parse_chapter(repo / "chapters" / "demo.md", repo)
    assert code == [(r.id, r.digest) for r in chapter.file_plan("hello.py")]
    chapter_path = repo / "chapters" / "demo.md"
    chapter_path.write_text(chapter_path.read_text().replace("return 2 * x if", "return 9 * x if"))
    assert main(["--root", str(repo), "notebooks", "--check"]) == 1
    assert "would change: notebooks/ch0-demo.ipynb" in capsys.readouterr().err
