"""A small document model rendered twice: to Markdown and to one self-contained HTML page.

The report is built as a list of :class:`Section` s holding blocks (paragraphs, lists,
tables, code, figures); :func:`markdown` and :func:`html` render the same content, so the
Markdown source and the HTML page cannot disagree. Inline markup is deliberately small:
```code```, ``**bold**`` and ``[text](target)``. The HTML embeds every figure as a base64
PNG and carries its own style sheet: it needs no other file to be viewed.
"""

from __future__ import annotations

import base64
import html as _html
import re
from dataclasses import dataclass, field

#: Verdict of a stage, as shown in the page.
STATUS_LABELS = {"passed": "PASSED", "failed": "FAILED", "error": "ERROR", "skipped": "SKIPPED"}


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of inline-marked text."""

    text: str


@dataclass(frozen=True)
class Items:
    """A bulleted list of inline-marked items."""

    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    """A table; ``numeric`` columns are right-aligned.

    Attributes:
        header: Column titles.
        rows: Cells, inline-marked text.
        numeric: Indices of right-aligned columns.
    """

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    numeric: tuple[int, ...] = ()


@dataclass(frozen=True)
class Code:
    """A preformatted block (program output, an error)."""

    text: str


@dataclass(frozen=True)
class Figure:
    """A PNG figure: embedded in the HTML, a file next to the Markdown.

    Attributes:
        name: File name under the report's ``figures/`` folder.
        png: The PNG bytes.
        caption: What it shows.
    """

    name: str
    png: bytes = field(repr=False)
    caption: str


Block = Paragraph | Items | Table | Code | Figure


@dataclass(frozen=True)
class Section:
    """A titled section with an optional verdict badge.

    Attributes:
        title: The heading.
        blocks: Its content.
        status: ``"passed"``, ``"failed"``, ``"error"``, ``"skipped"`` or ``""`` (no badge).
        anchor: The HTML id of the heading.
    """

    title: str
    blocks: tuple[Block, ...]
    status: str = ""
    anchor: str = ""


FIGURES = "figures"

_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")


def inline_html(text: str) -> str:
    """Inline markup to HTML: everything escaped, then code, bold and links."""
    pieces = _CODE.split(text)
    out = []
    for i, piece in enumerate(pieces):
        if i % 2:
            out.append(f"<code>{_html.escape(piece)}</code>")
            continue
        escaped = _html.escape(piece)
        escaped = _BOLD.sub(r"<strong>\1</strong>", escaped)
        escaped = _LINK.sub(r'<a href="\2">\1</a>', escaped)
        out.append(escaped)
    return "".join(out)


def _cell(text: str) -> str:
    return text.replace("|", r"\|").replace("\n", " ")


def markdown_table(table: Table) -> list[str]:
    """The table as Markdown lines: header, rule (``---:`` right-aligns a column), rows."""
    rule = ["---:" if i in table.numeric else "---" for i in range(len(table.header))]
    lines = ["| " + " | ".join(_cell(h) for h in table.header) + " |",
             "|" + "|".join(rule) + "|"]
    return lines + ["| " + " | ".join(_cell(c) for c in row) + " |" for row in table.rows]


def _markdown_block(block: Block) -> list[str]:
    if isinstance(block, Paragraph):
        return [block.text, ""]
    if isinstance(block, Items):
        return [f"- {item}" for item in block.items] + [""]
    if isinstance(block, Table):
        return [*markdown_table(block), ""]
    if isinstance(block, Code):
        return ["```text", block.text.rstrip("\n"), "```", ""]
    return [f"![{block.caption}]({FIGURES}/{block.name})", "", f"*{block.caption}*", ""]


def markdown(title: str, sections: list[Section], header: str) -> str:
    """Render the page as Markdown; ``header`` is an HTML comment line placed first."""
    lines = [header, f"# {title}", ""]
    for section in sections:
        badge = f" [{STATUS_LABELS[section.status]}]" if section.status else ""
        lines += [f"## {section.title}{badge}", ""]
        for block in section.blocks:
            lines += _markdown_block(block)
    return "\n".join(lines)


def _html_table(block: Table) -> str:
    def cells(row: tuple[str, ...], tag: str) -> str:
        return "".join(f'<{tag}{" class=num" if i in block.numeric else ""}>'
                       f"{inline_html(c)}</{tag}>" for i, c in enumerate(row))

    body = "".join(f"<tr>{cells(row, 'td')}</tr>" for row in block.rows)
    return f"<table><thead><tr>{cells(block.header, 'th')}</tr></thead><tbody>{body}</tbody>" \
           "</table>"


def _html_block(block: Block) -> str:
    if isinstance(block, Paragraph):
        return f"<p>{inline_html(block.text)}</p>"
    if isinstance(block, Items):
        return "<ul>" + "".join(f"<li>{inline_html(i)}</li>" for i in block.items) + "</ul>"
    if isinstance(block, Table):
        return _html_table(block)
    if isinstance(block, Code):
        return f"<pre>{_html.escape(block.text)}</pre>"
    data = base64.b64encode(block.png).decode("ascii")
    return (f'<figure><img alt="{_html.escape(block.caption)}" '
            f'src="data:image/png;base64,{data}"><figcaption>{inline_html(block.caption)}'
            "</figcaption></figure>")


_STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;max-width:70rem;margin:2rem auto;
padding:0 1rem;color:#1b1f23;line-height:1.45}
h1{font-size:1.7rem;border-bottom:2px solid #444;padding-bottom:.3rem}
h2{font-size:1.3rem;margin-top:2.2rem;border-bottom:1px solid #ccc;padding-bottom:.2rem}
table{border-collapse:collapse;margin:.6rem 0;font-size:.9rem}
th,td{border:1px solid #ccc;padding:.25rem .55rem;text-align:left;vertical-align:top}
th{background:#f2f2f2} td.num,th.num{text-align:right;font-variant-numeric:tabular-nums}
code{background:#f4f4f4;padding:0 .2rem;border-radius:3px;font-size:.88em}
pre{background:#f7f7f7;border:1px solid #ddd;padding:.6rem;overflow-x:auto;font-size:.82rem}
figure{margin:1rem 0} img{max-width:100%;border:1px solid #e2e2e2}
figcaption{font-size:.85rem;color:#555}
.badge{font-size:.75rem;font-weight:700;padding:.1rem .45rem;border-radius:4px;
margin-left:.6rem;vertical-align:middle;color:#fff}
.passed{background:#1a7f37}.failed{background:#cf222e}.error{background:#8250df}
.skipped{background:#6e7781}
nav ul{columns:2;font-size:.92rem}
"""


def html(title: str, sections: list[Section], header: str) -> str:
    """Render the page as one self-contained HTML document (figures embedded)."""
    toc = "".join(
        f'<li><a href="#{s.anchor}">{_html.escape(s.title)}</a>'
        + (f' <span class="badge {s.status}">{STATUS_LABELS[s.status]}</span>' if s.status
           else "") + "</li>"
        for s in sections if s.anchor)
    parts = ["<!DOCTYPE html>", header, '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{_html.escape(title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{_html.escape(title)}</h1>", f"<nav><ul>{toc}</ul></nav>"]
    for s in sections:
        badge = (f'<span class="badge {s.status}">{STATUS_LABELS[s.status]}</span>'
                 if s.status else "")
        anchor = f' id="{s.anchor}"' if s.anchor else ""
        parts.append(f"<section><h2{anchor}>{_html.escape(s.title)}{badge}</h2>")
        parts += [_html_block(b) for b in s.blocks]
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def figures_of(sections: list[Section]) -> dict[str, bytes]:
    """Every figure of the page: file name (under ``figures/``) -> PNG bytes."""
    return {b.name: b.png for s in sections for b in s.blocks if isinstance(b, Figure)}
