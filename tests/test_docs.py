"""The docs' measured tables are what docs/figures/*.json give (codegen/doc_tables.py), so figures
and words cannot drift; the README stays a front door; links between the docs resolve."""
import json
import re
import shutil
from pathlib import Path

import pytest

from codegen import doc_tables

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
README_MAX_LINES = 250
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("path", doc_tables.documents(ROOT), ids=lambda p: str(p.relative_to(ROOT)))
def test_committed_tables_match_the_committed_json(path):
    text = path.read_text()
    rendered = doc_tables.render_text(text, FIGURES)
    if rendered != text:
        diff = [f"{a!r} != {b!r}" for a, b in zip(text.splitlines(), rendered.splitlines()) if a != b][:3]
        pytest.fail(f"{path.relative_to(ROOT)}: tables differ from docs/figures (first lines: {diff}); "
                    "re-render with: python -c 'import codegen.doc_tables as t, pathlib; t.render(pathlib.Path(\".\"))'")


def test_every_table_is_used_once_or_more():
    used = {m.group("name") for p in doc_tables.documents(ROOT) for m in doc_tables.MARKER.finditer(p.read_text())}
    assert used == set(doc_tables.TABLES), f"rendered but unused: {set(doc_tables.TABLES) - used}; unknown: {used - set(doc_tables.TABLES)}"


def test_a_changed_figure_changes_the_table(tmp_path):
    """Control: the renderer reads the JSON (a figure changed in a copy shows in the README's table)."""
    figures = tmp_path / "figures"
    shutil.copytree(FIGURES, figures)
    summary = json.loads((figures / "summary.json").read_text())
    summary["runs"]["pid"]["max_mm"] = 99.125
    (figures / "summary.json").write_text(json.dumps(summary))
    text = (ROOT / "README.md").read_text()
    rendered = doc_tables.render_text(text, figures)
    assert rendered != text and "| PID only | 99.12 |" in rendered


def test_an_unknown_table_is_refused():
    with pytest.raises(KeyError, match="unknown table 'nope'"):
        doc_tables.render_text("<!-- table:nope -->\n<!-- /table -->\n", FIGURES)


def test_readme_is_a_front_door():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines, at most {README_MAX_LINES}"


@pytest.mark.parametrize("path", doc_tables.documents(ROOT) + [ROOT / "CHANGELOG.md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path):
    missing = [t for t in LINK.findall(path.read_text())
               if "://" not in t and not (path.parent / t).exists()]
    assert not missing, f"{path.relative_to(ROOT)}: links to missing files {missing}"


def test_publish_re_renders_only_a_checkouts_docs(tmp_path):
    from codegen.commands.publish import docs_root
    assert docs_root(FIGURES) == ROOT
    assert docs_root(tmp_path / "figures") is None
    (tmp_path / "docs").mkdir()
    assert docs_root(tmp_path / "docs" / "figures") is None, "no README beside docs/: not a checkout"


def test_publish_without_matiec_exits_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    """The PLC figures are tracked: publish refuses before any work rather than drop them."""
    from codegen.commands.cli import main
    monkeypatch.delenv("UW_MATIEC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path / "no-tools"))
    assert main(["publish", "--out", str(tmp_path / "figures")]) == 2
    assert "publish writes the PLC figures too: matiec (iec2c) not found" in capsys.readouterr().err
    assert not (tmp_path / "figures").exists()


def test_render_writes_no_document_when_a_table_fails(tmp_path):
    """A table that cannot be made leaves every document as it was (no half-rendered docs)."""
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    readme = "<!-- table:results -->\n<!-- /table -->\n"
    (tmp_path / "README.md").write_text(readme)
    (tmp_path / "docs" / "a.md").write_text(readme)
    with pytest.raises(FileNotFoundError):
        doc_tables.render(tmp_path)
    assert (tmp_path / "README.md").read_text() == readme and (tmp_path / "docs" / "a.md").read_text() == readme


FIGURE_PATH = re.compile(r"figures/([A-Za-z0-9_./{},-]+\.(?:json|png))")


def _expand(path: str) -> list[str]:
    """``a_{b,c}.json`` -> [a_b.json, a_c.json]."""
    m = re.search(r"\{([^{}]*)\}", path)
    return [path] if m is None else [q for alt in m.group(1).split(",")
                                     for q in _expand(path[:m.start()] + alt + path[m.end():])]


def test_every_figure_file_the_docs_cite_is_committed():
    """A figure file named in the docs (docs/figures/...) exists in the checkout: a measurement cited
    from a file nobody can open is no measurement (docs/figures/build/ was once ignored by git)."""
    missing = sorted({f"{p.relative_to(ROOT)}: figures/{name}" for p in doc_tables.documents(ROOT)
                      for m in FIGURE_PATH.finditer(p.read_text()) for name in _expand(m.group(1))
                      if not (FIGURES / name).is_file()})
    assert not missing, f"cited but not in docs/figures: {missing}"
