"""The README cites each paper by a full reference: authors, year, title and venue (issue 19)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def references() -> dict[str, str]:
    section = README.read_text("utf-8").split("\n## References\n", 1)[1].split("\n## ", 1)[0]
    items = re.split(r"\n- ", "\n" + section.strip())
    out = {}
    for item in items:
        m = re.match(r"\*\*(P\d)\*\* (.*)", item.strip(), re.S)
        if m:
            out[m.group(1)] = " ".join(m.group(2).split())
    return out


def test_every_paper_has_authors_year_title_and_venue():
    refs = references()
    assert sorted(refs) == ["P1", "P2", "P3"]
    for name, ref in refs.items():
        m = re.fullmatch(r"(.+?) \((\d{4})\)\. (.+?)\. (.*\*.+\*.*)", ref)
        assert m is not None, f"{name}: {ref!r} lacks authors (year). Title. *Venue*"
    assert "Neural Networks" in refs["P1"]
    assert "Simulation of Adaptive Behavior" in refs["P2"]
    assert "ICDL-EpiRob 2014" in refs["P3"]


def test_the_papers_table_gives_the_same_years():
    text = README.read_text("utf-8")
    refs = references()
    for name in refs:
        year = re.search(r"\((\d{4})\)", refs[name]).group(1)
        row = next(line for line in text.splitlines() if line.startswith(f"| {name} "))
        assert year in row, (name, row)
