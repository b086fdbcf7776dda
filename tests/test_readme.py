"""README.md's lesson table says what the lesson records say.

The table has one row per record of :data:`course_lib.lessons.LESSONS`, in their order, and no
other. A row's cells but the last are its record's, word for word:

* ``#``: the number of the record's notebook, with ``b``, ``c``, ... for a second, third record
  of the same notebook;
* ``lesson``: the record's ``title``, linked to its notebook (``notebooks/<notebook>``);
* ``algorithm``: starts with the record's ``algorithm`` (the config file's name) in capitals,
  ``_`` written ``-`` (``es_td3``: ``ES-TD3``); what follows is free;
* ``env id``: the record's ``env_id`` as code, followed by a note in brackets exactly where the
  record trains on other than the registered defaults (``env_kwargs``);
* ``pretrained``: the record's ``pretrained`` name as code;
* ``success bar``: the record's ``bar.description``.

The ``measured`` cell is prose from ``pretrained/manifest.json``: a published lesson has its
manifest entry there, and each count of steps (``77,801 steps``, ``565,844 env steps``) or
generations (``373 generations``) and each wall time in minutes (``31 min``) that the cell
names is the entry's, for the whole run or one of its stages (minutes rounded); an unpublished
lesson's cell says ``not published``.
"""

from __future__ import annotations

import json
import pathlib
import re
import string

import pytest

from course_lib.lessons import LESSONS

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
MANIFEST = ROOT / "pretrained" / "manifest.json"
HEADER = "| # | lesson | algorithm | env id | pretrained | success bar | measured |"
COLUMNS = ("#", "lesson", "algorithm", "env id", "pretrained", "success bar", "measured")


def _table_lines(lines: list[str]) -> tuple[int, int]:
    """Where the lesson table's rows are in README lines ``lines``: ``[start, end)``, below its header and separator."""
    assert lines.count(HEADER) == 1, f"README.md has no single lesson table headed {HEADER!r}"
    start = lines.index(HEADER) + 2
    end = start
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    return start, end


def lesson_table(text: str) -> list[dict[str, str]]:
    """The rows of the lesson table in README text ``text``, each ``{column: cell}``."""
    lines = text.splitlines()
    start, end = _table_lines(lines)
    rows = []
    for line in lines[start:end]:
        assert line.startswith("| ") and line.endswith(" |"), f"a table row is '| ... |': {line[:80]}"
        cells = [cell.strip() for cell in line[2:-2].split(" | ")]
        assert len(cells) == len(COLUMNS), f"a row of {len(cells)} cells, not {len(COLUMNS)}: {line[:80]}"
        rows.append(dict(zip(COLUMNS, cells, strict=True)))
    return rows


def with_row(text: str, row: str) -> str:
    """README text ``text`` with the line ``row`` added as the lesson table's last row."""
    lines = text.splitlines(keepends=True)
    end = _table_lines([line.rstrip("\n") for line in lines])[1]
    return "".join(lines[:end] + [row.rstrip("\n") + "\n"] + lines[end:])


ROWS = lesson_table(README.read_text(encoding="utf-8"))
ROW_OF = {row["pretrained"]: row for row in ROWS}


def row_of(name: str) -> dict[str, str]:
    lesson = LESSONS[name]
    code = f"`{lesson.pretrained}`"
    assert code in ROW_OF, f"README.md's lesson table has no row for {name} (pretrained {code})"
    return ROW_OF[code]


def row_number(name: str) -> str:
    """The ``#`` of a lesson's row: its notebook's number, and a letter for a later record of the same notebook."""
    notebook = LESSONS[name].notebook
    same = [n for n, lesson in LESSONS.items() if lesson.notebook == notebook]
    return str(int(notebook.split("_")[0])) + ("" if same.index(name) == 0 else string.ascii_lowercase[same.index(name)])


def manifest_counts(entry: dict) -> dict[str, set[int]]:
    """The steps, generations and minutes (rounded) of a manifest entry, its whole run's and each stage's."""
    runs = [entry, *entry.get("stages", ()), *entry.get("recipe", {}).get("stages", ())]
    counts = {"steps": set(), "generations": set(), "min": set()}
    for run in runs:
        for key, value in (("steps", run.get("steps")), ("generations", run.get("generations"))):
            if value is not None:
                counts[key].add(int(value))
        if run.get("wall_time_s") is not None:
            counts["min"].add(round(run["wall_time_s"] / 60))
    return counts


def test_the_table_has_a_row_for_each_lesson_and_no_other():
    assert [row["pretrained"] for row in ROWS] == [f"`{lesson.pretrained}`" for lesson in LESSONS.values()]
    assert [row["#"] for row in ROWS] == [row_number(name) for name in LESSONS]


@pytest.mark.parametrize("name", list(LESSONS))
def test_its_row_is_its_record(name):
    lesson, row = LESSONS[name], row_of(name)
    assert row["lesson"] == f"[{lesson.title}](notebooks/{lesson.notebook})"
    algorithm = lesson.algorithm.upper().replace("_", "-")
    assert re.match(rf"{re.escape(algorithm)}(?![\w-])", row["algorithm"]), (row["algorithm"], algorithm)
    env_id, _, note = row["env id"].partition(" ")
    assert env_id == f"`{lesson.env_id}`"
    if lesson.env_kwargs:
        assert note.startswith("(") and note.endswith(")"), f"{name} trains on {lesson.env_kwargs}: the env id's note says how"
    else:
        assert note == "", f"{name} trains on the registered env: its env id has no note"
    assert row["success bar"] == lesson.bar.description


@pytest.mark.parametrize("name", list(LESSONS))
def test_its_measured_cell_is_the_manifests(name):
    lesson, measured = LESSONS[name], row_of(name)["measured"]
    manifest = json.loads(MANIFEST.read_text())
    if not lesson.published:
        assert measured == "not published"
        return
    assert lesson.pretrained in manifest, f"{name} is published: pretrained/manifest.json has its agent's entry"
    entry = manifest[lesson.pretrained]
    assert entry["lesson"] == name and entry["env_id"] == lesson.env_id
    counts = manifest_counts(entry)
    named = {
        "steps": re.findall(r"(\d[\d,]*) (?:env )?steps\b", measured),
        "generations": re.findall(r"(\d[\d,]*) generations\b", measured),
        "min": re.findall(r"(\d+) min\b", measured),
    }
    for kind, numbers in named.items():
        for number in numbers:
            assert int(number.replace(",", "")) in counts[kind], f"{name}: {number} {kind} is not the manifest's {counts[kind]}"
