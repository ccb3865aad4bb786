"""docs/ARCHITECTURE.md's tables stay readable: no cell over 300 characters (detail goes into the
short sections under each table)."""

from __future__ import annotations

from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "ARCHITECTURE.md"
MAX_CELL = 300


def table_cells(text: str) -> list[tuple[int, str]]:
    """(line number, cell) of every cell of every Markdown table outside code blocks; a `|` inside
    backticks belongs to its cell."""
    out, fenced = [], False
    for n, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced or not line.lstrip().startswith("|"):
            continue
        cells, cur, code = [], "", False
        for ch in line.strip()[1:]:
            if ch == "`":
                code = not code
            if ch == "|" and not code:
                cells.append(cur.strip())
                cur = ""
            else:
                cur += ch
        out += [(n, c) for c in cells]
    return out


def long_cells(text: str, limit: int = MAX_CELL) -> list[str]:
    """`line N: M characters: <start of the cell>` for each cell over `limit` characters."""
    return [
        f"line {n}: {len(c)} characters: {c[:60]}" for n, c in table_cells(text) if len(c) > limit
    ]


def test_no_table_cell_of_the_architecture_doc_is_over_300_characters():
    assert long_cells(DOC.read_text()) == []


def test_the_check_finds_a_long_cell_and_reads_cells_as_markdown_does():
    text = "\n".join(
        [
            "| room | owns |",
            "| --- | --- |",
            f"| `a|b` | {'x' * 301} |",
            "```",
            f"| {'y' * 400} |",  # a code block, not a table
            "```",
            f"| ok | {'z' * 300} |",
        ]
    )
    cells = table_cells(text)
    assert (cells[0][1], cells[1][1]) == ("room", "owns") and (3, "`a|b`") in cells
    assert [line.split(":")[0] for line in long_cells(text)] == ["line 3"]
