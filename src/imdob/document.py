"""A small document model rendered to Markdown and to one self-contained HTML file.

The design report is built once as a list of blocks (:class:`Heading`, :class:`Paragraph`,
:class:`Table`, :class:`Image`, :class:`Math`, :class:`Code`) and rendered twice, so the
Markdown and the HTML always say the same thing. Inline text may use ``**bold**`` and
```code``` only; everything else is escaped.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

_INLINE = re.compile(r"(\*\*[^*]+\*\*|`[^`]+`)")


@dataclass(frozen=True)
class Heading:
    """A section heading; ``level`` 1 is the title."""

    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of inline text."""

    text: str


@dataclass(frozen=True)
class BulletList:
    """A list of inline-text items."""

    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    """A table of inline-text cells with an optional caption."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""


@dataclass(frozen=True)
class Image:
    """A PNG figure; ``path`` is relative to the report folder."""

    path: str
    caption: str


@dataclass(frozen=True)
class Math:
    """A display formula in LaTeX (rendered by code hosts; shown as source in the HTML)."""

    latex: str


@dataclass(frozen=True)
class Code:
    """A preformatted block (commands, TOML)."""

    text: str
    language: str = ""


Block = Heading | Paragraph | BulletList | Table | Image | Math | Code


def to_markdown(blocks: Sequence[Block]) -> str:
    """Render blocks as GitHub-flavoured Markdown with relative image links."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"{'#' * b.level} {b.text}")
        elif isinstance(b, Paragraph):
            out.append(b.text)
        elif isinstance(b, BulletList):
            out.append("\n".join(f"- {item}" for item in b.items))
        elif isinstance(b, Table):
            lines = [_md_row(b.header), "|" + "---|" * len(b.header)]
            lines += [_md_row(r) for r in b.rows]
            if b.caption:
                lines.insert(0, f"*{b.caption}*\n")
            out.append("\n".join(lines))
        elif isinstance(b, Image):
            out.append(f"![{b.caption}]({b.path})\n\n*{b.caption}*")
        elif isinstance(b, Math):
            out.append(f"$$\n{b.latex}\n$$")
        elif isinstance(b, Code):
            out.append(f"```{b.language}\n{b.text.rstrip()}\n```")
    return "\n\n".join(out) + "\n"


def to_html(blocks: Sequence[Block], root: Path, title: str) -> str:
    """Render blocks as one HTML page; images under ``root`` are inlined as data URIs.

    The page has no external reference of any kind (no scripts, fonts or links out), so it
    opens offline in any browser.
    """
    body: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f"<h{b.level}>{_inline(b.text)}</h{b.level}>")
        elif isinstance(b, Paragraph):
            body.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, BulletList):
            items = "".join(f"<li>{_inline(i)}</li>" for i in b.items)
            body.append(f"<ul>{items}</ul>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            rows = "".join(
                "<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in b.rows
            )
            caption = f"<caption>{_inline(b.caption)}</caption>" if b.caption else ""
            body.append(
                f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
            )
        elif isinstance(b, Image):
            data = base64.b64encode((root / b.path).read_bytes()).decode("ascii")
            body.append(
                f'<figure><img alt="{html.escape(b.caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline(b.caption)}</figcaption></figure>"
            )
        elif isinstance(b, Math):
            body.append(f'<pre class="math">{html.escape(b.latex)}</pre>')
        elif isinstance(b, Code):
            body.append(f"<pre><code>{html.escape(b.text.rstrip())}</code></pre>")
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>"
        f"<body><main>{''.join(body)}</main></body></html>\n"
    )


def _md_row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def _inline(text: str) -> str:
    parts = []
    for piece in _INLINE.split(text):
        if piece.startswith("**") and piece.endswith("**") and len(piece) > 4:
            parts.append(f"<strong>{html.escape(piece[2:-2])}</strong>")
        elif piece.startswith("`") and piece.endswith("`") and len(piece) > 2:
            parts.append(f"<code>{html.escape(piece[1:-1])}</code>")
        else:
            parts.append(html.escape(piece))
    return "".join(parts)


_STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#1d232a;
background:#fafbfc;margin:0;line-height:1.5}
main{max-width:62rem;margin:0 auto;padding:2rem 1.5rem 4rem;background:#fff}
h1{font-size:1.8rem;border-bottom:2px solid #2b6cb0;padding-bottom:.3rem}
h2{font-size:1.35rem;margin-top:2.2rem;border-bottom:1px solid #d8dee4;padding-bottom:.2rem}
h3{font-size:1.1rem;margin-top:1.5rem}
table{border-collapse:collapse;margin:1rem 0;font-size:.92rem}
caption{caption-side:top;text-align:left;font-style:italic;padding-bottom:.3rem}
th,td{border:1px solid #d0d7de;padding:.3rem .6rem;text-align:left;vertical-align:top}
th{background:#f0f3f6}
tbody tr:nth-child(even){background:#f8fafc}
code,pre{font-family:ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;font-size:.88rem}
pre{background:#f3f5f7;padding:.8rem;overflow-x:auto;border-radius:4px}
pre.math{background:#fff8e6}
figure{margin:1.2rem 0}
img{max-width:100%;height:auto;border:1px solid #e1e4e8}
figcaption{font-style:italic;font-size:.9rem;color:#57606a}
"""
