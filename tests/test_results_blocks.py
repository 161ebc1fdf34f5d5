"""Each user page states what is true of the code it ships with: its results block is the one its
committed data gives (``scripts/results_blocks.py``), and no date stands on a user page outside a
generated results block (earlier measurements live in CHANGELOG.md and docs/notes/)."""

from __future__ import annotations

import importlib.util
import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("results_blocks", ROOT / "scripts" / "results_blocks.py")
results_blocks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results_blocks)

FIX = "python scripts/results_blocks.py --write"
# the user pages: the README, the reference, the tutorials and the how-to guides; the development notes
# keep the record of earlier code as it was
PAGES = [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md") if "notes" not in p.parts)]
# pages whose dated captions another change of issue 49 moves: listed here, they may still carry one
PENDING: set[str] = set()
_DATE = re.compile(r"\b(?:19|20)\d\d-[01]\d-[0-3]\d\b")
_BLOCK = re.compile(r"<!-- results: (?P<name>[\w-]+) begin -->.*?<!-- results: (?P=name) end -->", re.S)
_SPEED_TABLE = re.compile(r"<!-- speed-table: begin -->.*?<!-- speed-table: end -->", re.S)


@pytest.mark.parametrize("name", list(results_blocks.BLOCKS))
def test_each_results_block_is_the_one_its_data_gives(name):
    page, data, _ = results_blocks.BLOCKS[name]
    fresh = results_blocks.render(name)
    assert results_blocks.on_page(name) == fresh, (
        f"{page}'s results block {name!r} is not what {data} gives: rewrite it with `{FIX}`")
    # the caption says when and where, from the data
    caption = fresh.split("\n", 1)[0]
    assert _DATE.search(caption), caption
    assert "core" in caption or "host" in caption, caption


def test_every_results_block_on_a_page_has_its_data():
    names = {m["name"] for page in PAGES for m in _BLOCK.finditer(page.read_text())}
    assert names == set(results_blocks.BLOCKS), "a results block without a renderer, or one missing"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_date_on_a_user_page_outside_its_results_block(page, request):
    rel = str(page.relative_to(ROOT))
    if rel in PENDING:
        request.applymarker(pytest.mark.xfail(reason="its dated caption is moved by another change",
                                              strict=False))
    text = _SPEED_TABLE.sub("", _BLOCK.sub("", page.read_text()))
    lines = [f"{rel}:{i}: {line.strip()}" for i, line in enumerate(text.splitlines(), 1)
             if _DATE.search(line)]
    assert not lines, ("a date outside a generated results block (move the history to CHANGELOG.md or "
                       "docs/notes/, or render it from data with scripts/results_blocks.py):\n"
                       + "\n".join(lines))


def test_the_script_names_a_stale_block_and_rewrites_it(tmp_path, monkeypatch, capsys):
    for page, _, _ in results_blocks.BLOCKS.values():
        (tmp_path / page).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / page, tmp_path / page)
    shutil.copytree(ROOT / "docs" / "bench", tmp_path / "docs" / "bench")
    shutil.copytree(ROOT / "docs" / "results", tmp_path / "docs" / "results")
    monkeypatch.setattr(results_blocks, "ROOT", tmp_path)
    page = tmp_path / "docs" / "mpc.md"
    page.write_text(page.read_text().replace("mean **0.867**", "mean **0.800**"))
    assert results_blocks.main([]) == 1
    err = capsys.readouterr().err
    assert "docs/mpc.md: mpc-fair differs from docs/results/mpc-fair.json" in err and FIX in err
    assert results_blocks.main(["--write"]) == 0
    assert "mean **0.867**" in page.read_text()
    assert results_blocks.main([]) == 0
    assert results_blocks.main(["no-such-block"]) == 2
