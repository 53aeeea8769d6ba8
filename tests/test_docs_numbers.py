"""Every number of docs/*.md that carries a marker equals its data file (docs/datarefs.py).

The markers, the tables and the rule for numbers without a marker are described in the
docstring of ``docs/datarefs.py``. The last tests run the checker on temporary pages with a
wrong number, a missing file and key, a stale table and an unmarked measured number, so the
checker is shown to fail where it must.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("datarefs", ROOT / "docs" / "datarefs.py")
datarefs = importlib.util.module_from_spec(_spec)
sys.modules["datarefs"] = datarefs  # dataclasses look their module up
_spec.loader.exec_module(datarefs)

PAGES = datarefs.pages()


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_marked_numbers_and_tables_match_their_data_files(page):
    problems = datarefs.check_page(page)
    assert not problems, (
        "\n"
        + "\n".join(map(str, problems))
        + ("\nre-run the script that wrote the file, then `python docs/datarefs.py --write`")
    )


@pytest.mark.parametrize(
    "page", [p for p in PAGES if p.name not in datarefs.EXCLUDED], ids=lambda p: p.name
)
def test_no_measured_number_without_a_marker(page):
    problems = [p for p in datarefs.check_page(page, unmarked=True) if "unmarked" in p.text]
    assert not problems, "\n" + "\n".join(map(str, problems))


def test_pages_use_markers():
    n = sum(p.read_text().count("<!-- data ") for p in PAGES)
    assert n >= 50, f"only {n} data markers in docs/*.md"


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    data = tmp_path / "data"
    data.mkdir()
    (data / "x.json").write_text(json.dumps({"a": {"b": [1.5, 0.01234]}, "n": 7}))
    (data / "t.md").write_text("| a |\n|---|\n| 1 |\n")
    monkeypatch.setattr(datarefs, "DATA", data)
    monkeypatch.setattr(datarefs, "_cache", {})
    return tmp_path


def _page(scratch: Path, text: str) -> Path:
    page = scratch / "p.md"
    page.write_text(text)
    return page


def test_checker_accepts_right_numbers(scratch):
    page = _page(
        scratch,
        "took 1.50<!-- data x.json a.b.0 .2f --> s, 12.3<!-- data x.json a.b.1 .1f 1000 --> mm,"
        " 7<!-- data x.json n d --> runs, 1.2%<!-- data x.json a.b.1 .1% -->\n"
        "<!-- data-table t.md -->\n| a |\n|---|\n| 1 |\n<!-- /data-table -->\n",
    )
    assert datarefs.check_page(page, unmarked=True) == []


def test_checker_fails_on_a_wrong_number_and_rewrites_it(scratch):
    page = _page(scratch, "intro\ntook 1.49<!-- data x.json a.b.0 .2f --> s\n")
    problems = datarefs.check_page(page)
    assert [str(p) for p in problems] == [
        "p.md:2: literal 1.49, data file gives 1.50 (x.json a.b.0)"
    ]
    datarefs.check_page(page, write=True)
    assert "took 1.50<!-- data" in page.read_text()
    assert datarefs.check_page(page) == []


def test_checker_fails_on_missing_file_key_and_literal(scratch):
    page = _page(
        scratch,
        "1<!-- data nope.json a d --> 2<!-- data x.json a.c d --> <!-- data x.json n d -->\n",
    )
    texts = [p.text for p in datarefs.check_page(page)]
    assert texts == [
        "no data file docs/data/nope.json (nope.json a)",
        "no key a.c in docs/data/x.json (x.json a.c)",
        "literal (none), data file gives 7 (x.json n)",
    ]


def test_checker_fails_on_a_stale_table(scratch):
    page = _page(scratch, "<!-- data-table t.md -->\n| a |\n|---|\n| 2 |\n<!-- /data-table -->\n")
    assert [p.text for p in datarefs.check_page(page)] == ["table differs from docs/data/t.md"]
    datarefs.check_page(page, write=True)
    assert "| 1 |" in page.read_text()
    assert datarefs.check_page(page) == []


def test_checker_flags_unmarked_measured_numbers_only_in_prose(scratch):
    page = _page(
        scratch,
        "a median of 0.386 ms and 8.0× faster, 2.7 cm; a push of 0.3 s<!-- spec -->\n"
        "| 15.8 mm | in a table |\n`took 3 s` in code, and 50 ms is the period\n"
        "```\n12 ms in a block\n```\n",
    )
    texts = [p.text for p in datarefs.check_page(page, unmarked=True)]
    assert texts == [
        "unmarked number '0.386 ms'",
        "unmarked number '8.0×'",
        "unmarked number '2.7 cm'",
        "unmarked number '15.8 mm'",
    ]


def test_the_params_table_of_the_api_page_has_every_field_and_default(tmp_path):
    import dataclasses

    from centauro_gait.planning.params import Params

    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    out = tmp_path / "params.md"
    hooks.params_table(out)
    rows = {r.split("|")[1].strip(" `"): r for r in out.read_text().splitlines()[2:]}
    for f in dataclasses.fields(Params):
        assert f.name in rows, f.name
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        assert f"`{default!r}`" in rows[f.name]
        assert rows[f.name].rstrip(" |").split("|")[-1].strip(), f"{f.name}: no description"
    assert ":data:" not in out.read_text() and ":mod:" not in out.read_text()
    assert '--8<-- "figures/params.md"' in (ROOT / "docs" / "api.md").read_text()


def test_rendered_tables_are_those_of_their_json_files():
    """The tables benchmarks/render_perf.py writes (docs/data/perf_*.md, support_forms.md)
    equal what it renders now from the JSON files, so a re-run benchmark cannot leave a stale
    table behind (the pages' copies are checked against these files above)."""
    spec = importlib.util.spec_from_file_location(
        "render_perf", ROOT / "benchmarks" / "render_perf.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    stale = [
        name
        for name, text in mod.tables().items()
        if (ROOT / "docs" / "data" / name).read_text() != text + "\n"
    ]
    assert not stale, f"re-run python benchmarks/render_perf.py: {stale} differ from their JSON"
