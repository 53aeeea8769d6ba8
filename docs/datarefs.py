"""Numbers in docs/*.md come from data files: check them, or rewrite them from the files.

Markers (the contract of every page, see the rules of the project):

* ``0.591<!-- data bench_mpc.json fast.median_ms .3f -->``: the literal right before the
  comment must equal ``format(value * SCALE, FMT)`` where ``value`` is the ``KEY`` of
  ``docs/data/FILE``. ``KEY`` is a dotted path: an integer part indexes a list, any other
  part is a dict key (the longest match when keys hold dots: ``files.joints.npz``), and
  ``min``, ``max``, ``len``, ``sum`` aggregate a list of numbers; a ``KEY`` whose parts hold
  spaces is written in double quotes. ``FMT`` is a Python format spec (``.3f``, ``.1%``,
  ``d``, ``.0f``, ``.1e``); the optional ``SCALE`` a float multiplier applied before
  formatting (``1000`` for m -> mm).
  With ``FMT`` ``d`` the scaled value is rounded to an integer first.
* ``<!-- data-table NAME.md -->`` ... ``<!-- /data-table -->``: the lines between must be the
  exact text of ``docs/data/NAME.md`` (trailing blank lines ignored).

Numbers without a marker. A page may still quote a number without a marker when it is not a
measurement. The checker (``--unmarked``, and ``tests/test_docs_numbers.py``) flags every
*measured-looking* number in the prose of a page: digits followed by a unit of time, length,
speed, memory, a percentage or a ratio (``ms``, ``s``, ``µs``, ``min``, ``mm``, ``cm``,
``m/s``, ``mm/s``, ``%``, ``×``, ``MiB``, ``MB``, ``GB``, ``kB``). Not flagged:

* numbers inside fenced code blocks and inline code (commands, file contents, code), and in
  the attributes of HTML tags (``width="100%"``);
* numbers inside ``data-table`` blocks (checked against their file instead);
* a number carrying a ``data`` marker;
* a number carrying ``<!-- spec -->``: a specification constant that the page states rather
  than measures: a Table 1 value of the report or a ``Params`` default, a bound of an issue's
  target, an input of a scenario (a push of 0.3 s, a segment of 0.1 m/s). Every such number is
  marked by hand, one by one, so that a measured figure cannot pass as one by accident;
* the literals of ``ALLOW`` below (constants every page uses: the MPC period, the IK rate).

Markdown tables are prose here: a hand-typed table of measured figures is flagged (make it a
``data-table``). Numbers in the units not listed above (N, kg, m, rad, Hz, °, counts) are not
flagged: they are mostly inputs; where they are measured they should still get a marker.

Pages in ``EXCLUDED`` are not scanned for unmarked numbers (their markers are still checked):
``EXCLUDED_BEING_REWRITTEN`` were being rewritten by other sessions when this checker was
written, ``NOT_YET_MARKED`` quote measurements that no script has written to a data file yet.
Both lists are to be emptied. ``README.md`` is checked for its markers only.

    python docs/datarefs.py --check      # every mismatch: page:line: ..., exit 1 if any
    python docs/datarefs.py --unmarked   # every measured-looking number without a marker
    python docs/datarefs.py --write      # rewrite literals and tables from the data files
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

DOCS = Path(__file__).resolve().parent
DATA = DOCS / "data"

#: pages other sessions were rewriting when this checker came: not scanned for unmarked numbers
#: (the lead empties this list after the merge, once they carry their markers)
EXCLUDED_BEING_REWRITTEN: tuple[str, ...] = ()
#: pages whose measured numbers have no data file yet: not scanned for unmarked numbers until
#: re-measured by a script; every number of such a page is to be treated as unverified (none now)
NOT_YET_MARKED: tuple[str, ...] = ()
#: checked for its markers (the Quickstart's time and size), not a page of the site
README = DOCS.parent / "README.md"
EXCLUDED = EXCLUDED_BEING_REWRITTEN + NOT_YET_MARKED + (README.name,)

#: constants quoted without a marker on every page (not measurements)
ALLOW = (
    "50 ms",  # the MPC period Δt of Table 1
    "0.05 s",  # the same
    "1 ms",  # the IK period (1 kHz) and the step bound of the fast path
    "1 mm",  # the fall detector's ZMP tolerance (walk.safety)
)

NUM = r"[-−+]?(?:\d[\d,]*)?\.?\d+(?:[eE][-+]?\d+)?%?"
MARKER = re.compile(
    r"(?P<lit>" + NUM + r")?<!-- data (?P<file>\S+) (?P<key>\"[^\"]+\"|\S+) (?P<fmt>\S+)"
    r"(?: (?P<scale>\S+))? -->"
)
TABLE_OPEN = re.compile(r"^\s*<!-- data-table (?P<file>\S+) -->\s*$")
TABLE_CLOSE = re.compile(r"^\s*<!-- /data-table -->\s*$")
UNITS = r"(?:ms|µs|us|min|s|mm/s|m/s|mm|cm|MiB|MB|GB|kB|KiB|%|×)"
_MARK = r"<!-- (?:data|spec)[^>]*-->"
MEASURED = re.compile(
    r"(?<![\w.\-/])(?P<num>\d+(?:\.\d+)?(?:\s*[-–]\s*\d+(?:\.\d+)?)?)"
    r"(?P<mark>" + _MARK + r")?\s?(?P<unit>" + UNITS + r")(?![\w/])(?P<tail>(?:" + _MARK + r")?)"
)
CODE_SPAN = re.compile(r"`[^`]*`")
HTML_TAG = re.compile(r"<[a-zA-Z][^>]*(?:>|$)")  # attributes of an HTML tag (not comments)
MISSING = object()


@dataclass
class Problem:
    page: str
    line: int
    text: str

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.text}"


def lookup(data: object, key: str) -> object:
    """``KEY`` (dotted path, or one in double quotes when a part holds spaces) of a loaded
    JSON value, or ``MISSING``."""
    parts = key.strip('"').split(".")
    while parts:
        part = parts.pop(0)
        if isinstance(data, dict):
            # a dict key may hold dots ("joints.npz"): the longest join of the next parts
            for n in range(len(parts), -1, -1):
                joined = ".".join([part, *parts[:n]])
                if joined in data:
                    data, parts = data[joined], parts[n:]
                    break
            else:
                return MISSING
        elif isinstance(data, list) and part in AGGREGATES and data:
            data = AGGREGATES[part](data)
        elif isinstance(data, list) and re.fullmatch(r"-?\d+", part):
            i = int(part)
            if not -len(data) <= i < len(data):
                return MISSING
            data = data[i]
        else:
            return MISSING
    return data


#: a last KEY part applied to a list of numbers (``prime_ms.max``)
AGGREGATES = {"min": min, "max": max, "len": len, "sum": sum}

_cache: dict[str, object] = {}


def load(file: str) -> object:
    if file not in _cache:
        path = DATA / file
        _cache[file] = json.loads(path.read_text()) if path.is_file() else MISSING
    return _cache[file]


def expected(file: str, key: str, fmt: str, scale: str | None) -> str:
    """The formatted value a marker asks for; raises ``LookupError``/``ValueError`` if it cannot."""
    data = load(file)
    if data is MISSING:
        raise LookupError(f"no data file docs/data/{file}")
    value = lookup(data, key)
    if value is MISSING:
        raise LookupError(f"no key {key} in docs/data/{file}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{key} in docs/data/{file} is {value!r}, not a number")
    if scale is not None:
        value = value * float(scale)
    if fmt.endswith("d"):
        value = round(value)
    return format(value, fmt)


def _fences(lines: list[str]) -> list[bool]:
    """For each line: inside a fenced code block (fence lines included)."""
    inside, out, fence = False, [], ""
    for line in lines:
        s = line.lstrip()
        if not inside and (s.startswith("```") or s.startswith("~~~")):
            inside, fence = True, s[:3]
            out.append(True)
        elif inside and s.startswith(fence):
            inside = False
            out.append(True)
        else:
            out.append(inside)
    return out


def pages() -> list[Path]:
    """docs/*.md and the README (whose Quickstart quotes docs/data/quickstart.json)."""
    return [*sorted(DOCS.glob("*.md")), README]


def check_page(path: Path, write: bool = False, unmarked: bool = False) -> list[Problem]:
    """The problems of one page; with ``write``, rewrite its literals and tables first."""
    lines = path.read_text().split("\n")
    code = _fences(lines)
    problems: list[Problem] = []
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        m = TABLE_OPEN.match(line) if not code[i] else None
        if m:
            j = i + 1
            while j < len(lines) and not TABLE_CLOSE.match(lines[j]):
                j += 1
            if j == len(lines):
                problems.append(Problem(path.name, i + 1, "data-table without its end marker"))
                out.extend(lines[i:])
                break
            body = "\n".join(lines[i + 1 : j]).rstrip("\n")
            src = DATA / m["file"]
            if not src.is_file():
                problems.append(Problem(path.name, i + 1, f"no data file docs/data/{m['file']}"))
                out.extend(lines[i : j + 1])
            else:
                want = src.read_text().rstrip("\n")
                if body != want:
                    problems.append(
                        Problem(path.name, i + 1, f"table differs from docs/data/{m['file']}")
                    )
                out.extend([line, *(want.split("\n") if write else lines[i + 1 : j]), lines[j]])
            i = j + 1
            continue
        if not code[i]:
            line = _markers(path.name, i + 1, line, problems, write)
            if unmarked and path.name not in EXCLUDED:
                _unmarked(path.name, i + 1, line, problems)
        out.append(line)
        i += 1
    if write:
        new = "\n".join(out)
        if new != path.read_text():
            path.write_text(new)
    return problems


def _markers(page: str, lineno: int, line: str, problems: list[Problem], write: bool) -> str:
    def fix(m: re.Match) -> str:
        ref = f"({m['file']} {m['key']})"
        try:
            want = expected(m["file"], m["key"], m["fmt"], m["scale"])
        except (LookupError, ValueError) as exc:
            problems.append(Problem(page, lineno, f"{exc} {ref}"))
            return m[0]
        have = m["lit"] or ""
        if have.replace("−", "-") != want:
            problems.append(
                Problem(page, lineno, f"literal {have or '(none)'}, data file gives {want} {ref}")
            )
            if write:
                return want + m[0][len(have) :]
        return m[0]

    return MARKER.sub(fix, line)


def _unmarked(page: str, lineno: int, line: str, problems: list[Problem]) -> None:
    prose = CODE_SPAN.sub(lambda m: " " * len(m[0]), line)
    prose = HTML_TAG.sub(lambda m: " " * len(m[0]), prose)
    for m in MEASURED.finditer(prose):
        if m["mark"] or m["tail"]:
            continue
        literal = f"{m['num']} {m['unit']}" if m["unit"] not in "%×" else m[0].strip()
        if any(literal == a or m[0].startswith(a) for a in ALLOW):
            continue
        problems.append(Problem(page, lineno, f"unmarked number {m[0].strip()!r}"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--check", action="store_true", help="list every mismatch, exit 1 if any")
    g.add_argument("--write", action="store_true", help="rewrite literals and tables")
    g.add_argument("--unmarked", action="store_true", help="also list unmarked numbers")
    ap.add_argument("pages", nargs="*", type=Path, help="pages (default: docs/*.md)")
    args = ap.parse_args(argv)
    problems: list[Problem] = []
    for page in args.pages or pages():
        problems += check_page(page, write=args.write, unmarked=args.unmarked)
    if args.write:
        left = [p for page in args.pages or pages() for p in check_page(page)]
        print(f"rewrote {len(problems) - len(left)} number(s)/table(s); {len(left)} left")
        problems = left
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
