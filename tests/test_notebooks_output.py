"""The notebooks run as the README says, and leave nothing behind.

The README's command (``jupyter nbconvert --to notebook --execute --output-dir DIR
notebooks/*.ipynb``) is the one that runs them, from any folder; a notebook writes
nothing outside its output folder: notebook 01 shows its figures from a temporary
folder that it removes (it used to leave one of six PNGs per run in the system's
temporary folder).
"""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
PYPROJECT = (ROOT / "pyproject.toml").read_text(encoding="utf-8")


def readme_notebook_commands() -> list[str]:
    """The README's bash lines that install or run the notebooks."""
    blocks = re.findall(r"^```bash\n(.*?)^```", README, flags=re.M | re.S)
    lines = [line.split("  #", 1)[0].strip() for block in blocks for line in block.splitlines()]
    return [line for line in lines if "notebooks" in line]


def test_the_readme_installs_and_runs_the_notebooks():
    commands = readme_notebook_commands()
    assert 'pip install -e ".[notebooks]"' in commands
    run = [c for c in commands if c.startswith("jupyter nbconvert")]
    assert run == ["jupyter nbconvert --to notebook --execute --output-dir out/notebooks notebooks/*.ipynb"]
    extra = re.search(r"^notebooks = \[(.*)\]$", PYPROJECT, flags=re.M)
    assert extra and '"nbconvert' in extra.group(1) and '"ipykernel' in extra.group(1)


@pytest.mark.slow
@pytest.mark.notebook
def test_notebook_01_leaves_nothing_outside_its_output_folder(tmp_path):
    if shutil.which("jupyter", path=str(Path(sys.executable).parent)) is None:
        pytest.skip("nbconvert is not installed (pip install -e '.[notebooks]')")
    jupyter = str(Path(sys.executable).parent / "jupyter")
    cwd, scratch, home = tmp_path / "cwd", tmp_path / "tmp", tmp_path / "home"  # home: Jupyter's and IPython's state
    for folder in (cwd, scratch, home):
        folder.mkdir()
    notebook = cwd / "notebooks" / "01_reproduce_paper.ipynb"
    notebook.parent.mkdir()
    shutil.copy(ROOT / "notebooks" / notebook.name, notebook)
    env = {"PATH": str(Path(sys.executable).parent), "HOME": str(home), "TMPDIR": str(scratch),
           "MPLBACKEND": "Agg", "MPLCONFIGDIR": str(tmp_path / "mpl"), "JUPYTER_PLATFORM_DIRS": "1",
           "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime")}
    done = subprocess.run([jupyter, "nbconvert", "--to", "notebook", "--execute", "--output-dir", "out/notebooks",
                           "notebooks/01_reproduce_paper.ipynb"], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    left = sorted(p.relative_to(cwd).as_posix() for p in cwd.rglob("*") if p.is_file())
    assert left == ["notebooks/01_reproduce_paper.ipynb", "out/notebooks/01_reproduce_paper.ipynb"]
    assert sorted(p.relative_to(scratch).as_posix() for p in scratch.rglob("*")) == []  # nor in the temporary folder
    assert "image/png" in (cwd / "out" / "notebooks" / notebook.name).read_text()  # the figures were shown


def test_the_readme_names_every_notebook():
    start = README.index("## What is where")
    where = README[start:README.index("\n## ", start + 1)]
    for notebook in sorted((ROOT / "notebooks").glob("*.ipynb")):
        assert f"`{notebook.stem}`" in where, f"README's 'What is where' does not name {notebook.stem}"
