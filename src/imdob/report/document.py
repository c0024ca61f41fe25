"""A small document model rendered to Markdown and to one self-contained HTML file.

The design report is built once as a list of blocks (:class:`Heading`, :class:`Paragraph`,
:class:`Table`, :class:`Image`, :class:`Math`, :class:`Code`) and rendered twice, so the
Markdown and the HTML always say the same thing. Inline text may use ``**bold**``,
```code``` and links to a heading of the same document, ``[text](#Heading text)`` (the target
is the heading's exact text; the link points to that heading's anchor in each rendering, and a
target that is no heading is refused); everything else is escaped. Formulas are LaTeX in the
Markdown and MathML in the HTML, which browsers draw natively: the page loads no script and no
font.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

#: A link's target: a heading's text (parentheses in it one deep).
_TARGET = r"(?:[^()]|\([^()]*\))+"
_INLINE = re.compile(rf"(\*\*[^*]+\*\*|`[^`]+`|\[[^\]]+\]\(#{_TARGET}\))")
_LINK = re.compile(rf"\[([^\]]+)\]\(#({_TARGET})\)")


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
    """A display formula: LaTeX for the Markdown (code hosts render it) and the same formula
    as a MathML ``<math>`` element for the HTML (:func:`imdob.exact.typeset.equation` gives
    both from SymPy expressions)."""

    latex: str
    mathml: str


@dataclass(frozen=True)
class Code:
    """A preformatted block (commands, TOML)."""

    text: str
    language: str = ""


Block = Heading | Paragraph | BulletList | Table | Image | Math | Code


def to_markdown(blocks: Sequence[Block]) -> str:
    """Render blocks as GitHub-flavoured Markdown with relative image links.

    Raises
    ------
    ValueError
        An inline link whose target is no heading of ``blocks``.
    """
    slugs = _first_anchors(_heading_anchors(blocks, _github_slug, 1))

    def text(t: str) -> str:
        return _LINK.sub(lambda m: f"[{m[1]}](#{_target(slugs, m[2])})", t)

    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"{'#' * b.level} {b.text}")
        elif isinstance(b, Paragraph):
            out.append(text(b.text))
        elif isinstance(b, BulletList):
            out.append("\n".join(f"- {text(item)}" for item in b.items))
        elif isinstance(b, Table):
            lines = [_md_row(b.header), "|" + "---|" * len(b.header)]
            lines += [_md_row(tuple(text(c) for c in r)) for r in b.rows]
            if b.caption:
                lines.insert(0, f"*{text(b.caption)}*\n")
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

    Raises
    ------
    ValueError
        An inline link whose target is no heading of ``blocks``.
    """
    pairs = _heading_anchors(blocks, _anchor, 2)
    links = _first_anchors(pairs)
    anchors = iter(anchor for _, anchor in pairs)
    body: list[str] = []
    toc: list[str] = []

    def inline(text: str) -> str:
        return _inline_html(text, links)

    for b in blocks:
        if isinstance(b, Heading):
            if b.level == 1:
                body.append(f"<h1>{inline(b.text)}</h1>")
                continue
            anchor = next(anchors)
            if b.level == 2:
                toc.append(f'<li><a href="#{anchor}">{inline(b.text)}</a></li>')
                if len(toc) == 1:
                    body.append(_TOC_MARK)
            body.append(f'<h{b.level} id="{anchor}">{inline(b.text)}</h{b.level}>')
        elif isinstance(b, Paragraph):
            body.append(f"<p>{inline(b.text)}</p>")
        elif isinstance(b, BulletList):
            items = "".join(f"<li>{inline(i)}</li>" for i in b.items)
            body.append(f"<ul>{items}</ul>")
        elif isinstance(b, Table):
            body.append(_html_table(b, links))
        elif isinstance(b, Image):
            data = base64.b64encode((root / b.path).read_bytes()).decode("ascii")
            body.append(
                f'<figure><img alt="{html.escape(b.caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{inline(b.caption)}</figcaption></figure>"
            )
        elif isinstance(b, Math):
            body.append(f'<div class="math">{b.mathml}</div>')
        elif isinstance(b, Code):
            body.append(f"<pre><code>{html.escape(b.text.rstrip())}</code></pre>")
    if _TOC_MARK in body:
        # A contents box only when there are at least two sections to jump between.
        nav = (
            f'<nav class="toc" aria-label="Contents"><p>Contents</p><ol>{"".join(toc)}</ol></nav>'
            if len(toc) >= 2
            else ""
        )
        body[body.index(_TOC_MARK)] = nav
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>"
        f"<body><main>{''.join(body)}</main></body></html>\n"
    )


_TOC_MARK = "\0toc\0"
#: Characters from which a table column counts as long text (see :func:`_html_table`).
_LONG_CELL = 28
_NUMERIC = re.compile(r"[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?(/\d+)?")


def _anchor(text: str, taken: set[str]) -> str:
    base = "sec-" + (re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "x")
    anchor, n = base, 2
    while anchor in taken:
        anchor, n = f"{base}-{n}", n + 1
    taken.add(anchor)
    return anchor


def _heading_anchors(
    blocks: Sequence[Block], slug: Callable[[str, set[str]], str], min_level: int
) -> list[tuple[str, str]]:
    """``(text, anchor)`` of every heading from ``min_level`` down, in order; ``slug(text,
    taken)`` makes an anchor not in ``taken`` and adds it."""
    taken: set[str] = set()
    return [
        (b.text, slug(b.text, taken))
        for b in blocks
        if isinstance(b, Heading) and b.level >= min_level
    ]


def _first_anchors(pairs: list[tuple[str, str]]) -> dict[str, str]:
    """Heading text -> the anchor of its first heading (what a link to that text reaches)."""
    out: dict[str, str] = {}
    for text, anchor in pairs:
        out.setdefault(text, anchor)
    return out


def _github_slug(text: str, taken: set[str]) -> str:
    """The anchor GitHub gives a Markdown heading: lower case, punctuation dropped, spaces as
    hyphens, ``-1``, ``-2``, ... after a repeated one."""
    base = re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")
    anchor, n = base, 1
    while anchor in taken:
        anchor, n = f"{base}-{n}", n + 1
    taken.add(anchor)
    return anchor


def _target(links: dict[str, str], heading: str) -> str:
    """The anchor a link to ``heading`` points to; ``ValueError`` if there is no such heading."""
    if heading not in links:
        raise ValueError(f"link target must be a heading of the document, got {heading!r}")
    return links[heading]


def _html_table(t: Table, links: dict[str, str]) -> str:
    """A table in a horizontal-scroll wrapper; all-numeric columns are right-aligned, and
    columns with long text keep a minimum width, so a narrow screen scrolls the table instead
    of folding such a column one word per line."""
    columns = [  # the text as shown: a link counts by its label
        [_LINK.sub(r"\1", r[i]).strip() for r in t.rows if i < len(r)] for i in range(len(t.header))
    ]
    classes = []
    for head, cells in zip(t.header, columns, strict=True):
        numeric = any(_NUMERIC.fullmatch(c) for c in cells) and all(
            _NUMERIC.fullmatch(c) or c in ("", "-") for c in cells
        )
        long = max(map(len, [head, *cells])) >= _LONG_CELL
        names = " ".join(n for n, on in (("num", numeric), ("long", long)) if on)
        classes.append(f' class="{names}"' if names else "")

    def cell(tag: str, i: int, text: str) -> str:
        cls = classes[i] if i < len(classes) else ""
        return f"<{tag}{cls}>{_inline_html(text, links)}</{tag}>"

    head = "".join(cell("th", i, h) for i, h in enumerate(t.header))
    rows = "".join(
        "<tr>" + "".join(cell("td", i, c) for i, c in enumerate(r)) + "</tr>" for r in t.rows
    )
    # The caption sits outside the scroll box, so it keeps the text width on narrow tables
    # and stays put while a wide table scrolls sideways.
    caption = f"<figcaption>{_inline_html(t.caption, links)}</figcaption>" if t.caption else ""
    return (
        f'<figure class="tbl">{caption}<div class="table-wrap"><table><thead><tr>{head}</tr>'
        f"</thead><tbody>{rows}</tbody></table></div></figure>"
    )


def _md_row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def _inline_html(text: str, links: dict[str, str]) -> str:
    """Inline text as HTML: bold, code and links to a heading (``links``: text -> anchor)."""
    parts = []
    for piece in _INLINE.split(text):
        link = _LINK.fullmatch(piece)
        if link:
            parts.append(f'<a href="#{_target(links, link[2])}">{html.escape(link[1])}</a>')
        elif piece.startswith("**") and piece.endswith("**") and len(piece) > 4:
            parts.append(f"<strong>{html.escape(piece[2:-2])}</strong>")
        elif piece.startswith("`") and piece.endswith("`") and len(piece) > 2:
            parts.append(f"<code>{html.escape(piece[1:-1])}</code>")
        else:
            parts.append(html.escape(piece))
    return "".join(parts)


_STYLE = """
:root{--ink:#1f2328;--muted:#59636e;--line:#d1d9e0;--soft:#f6f8fa;--accent:#1f5fa8;
--rule:#8c959f}
*{box-sizing:border-box}
html{-webkit-text-size-adjust:100%;text-size-adjust:100%}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"Helvetica Neue",Arial,sans-serif;
color:var(--ink);background:#eef1f4;margin:0;line-height:1.6;font-size:16px}
main{max-width:60rem;margin:2rem auto;padding:2.5rem 3rem 4rem;background:#fff;
border:1px solid #e1e6eb;border-radius:6px;box-shadow:0 1px 3px rgba(31,35,40,.06)}
h1,h2,h3{line-height:1.25;color:#111418;font-weight:650}
h1{font-size:2rem;margin:0 0 1rem;padding-bottom:.6rem;border-bottom:3px solid var(--accent);
letter-spacing:-.01em}
h1+p{color:var(--muted);font-size:1.02rem}
h2{font-size:1.4rem;margin:2.8rem 0 1rem;padding-bottom:.35rem;border-bottom:1px solid var(--line);
scroll-margin-top:1rem}
h3{font-size:1.12rem;margin:1.8rem 0 .6rem;scroll-margin-top:1rem}
p,ul{margin:.7rem 0}
ul{padding-left:1.4rem}
li{margin:.35rem 0}
strong{font-weight:650}
a{color:var(--accent);text-decoration:none}
a:hover{text-decoration:underline}
nav.toc{background:var(--soft);border:1px solid var(--line);border-radius:6px;
padding:.8rem 1.4rem;margin:1.5rem 0 .5rem;display:inline-block;min-width:16rem}
nav.toc p{margin:0 0 .3rem;font-weight:650;font-size:.8rem;text-transform:uppercase;
letter-spacing:.06em;color:var(--muted)}
nav.toc ol{list-style:none;margin:0;padding:0;columns:2;column-gap:2.5rem}
nav.toc li{margin:0;padding:.1rem 0;break-inside:avoid}
figure.tbl{margin:1.3rem 0 1.7rem;text-align:left}
figure.tbl figcaption{margin:0 0 .45rem;max-width:none;font-size:.88rem;color:var(--muted)}
.table-wrap{overflow-x:auto;-webkit-overflow-scrolling:touch;
background:linear-gradient(90deg,#fff 40%,rgba(255,255,255,0)) left/2.5rem 100% no-repeat local,
linear-gradient(270deg,#fff 40%,rgba(255,255,255,0)) right/2.5rem 100% no-repeat local,
radial-gradient(farthest-side at 0 50%,rgba(31,35,40,.2),rgba(31,35,40,0)) left/.8rem 100%
no-repeat scroll,
radial-gradient(farthest-side at 100% 50%,rgba(31,35,40,.2),rgba(31,35,40,0)) right/.8rem 100%
no-repeat scroll}
table{border-collapse:collapse;font-size:.88rem;line-height:1.45}
th,td{border-bottom:1px solid var(--line);padding:.38rem .75rem;text-align:left;vertical-align:top}
thead th{background:rgba(31,35,40,.035);border-top:1.5px solid var(--rule);
border-bottom:1.5px solid var(--rule);font-weight:600;vertical-align:bottom}
tbody tr:last-child td{border-bottom:1.5px solid var(--rule)}
tbody tr:nth-child(even){background:rgba(31,35,40,.018)}
tbody tr:hover{background:rgba(31,95,168,.055)}
.num{text-align:right;font-variant-numeric:tabular-nums}
td.num{white-space:nowrap}
.long{min-width:10rem}
code,pre{font-family:ui-monospace,SFMono-Regular,"SF Mono",Menlo,Consolas,"Liberation Mono",
monospace;font-size:.86em}
:not(pre)>code{background:var(--soft);border:1px solid #e5e9ed;border-radius:4px;
padding:.05em .3em;overflow-wrap:anywhere}
pre{background:var(--soft);border:1px solid #e1e6eb;padding:.85rem 1rem;overflow-x:auto;
border-radius:6px;line-height:1.45;margin:1rem 0}
pre code{font-size:inherit}
div.math{overflow-x:auto;margin:1rem 0;padding:.5rem 1rem;background:#fffaf0;
border-left:3px solid #d4a23c;border-radius:4px}
math[display=block]{font-size:1.15em;margin:0}
figure{margin:1.8rem 0;text-align:center;break-inside:avoid}
img{max-width:100%;height:auto;display:block;margin:0 auto;border:1px solid #e6e9ed;
border-radius:4px;background:#fff}
figcaption{font-size:.88rem;color:var(--muted);margin:.6rem auto 0;max-width:44rem}
@media (max-width:700px){
body{font-size:15px;background:#fff}
main{margin:0;padding:1.2rem 1rem 3rem;border:0;border-radius:0;box-shadow:none}
h1{font-size:1.55rem}
h2{font-size:1.22rem;margin-top:2.2rem}
nav.toc{display:block;min-width:0}
nav.toc ol{columns:1}
th,td{padding:.32rem .5rem}
figure:not(.tbl){margin-left:-.6rem;margin-right:-.6rem}
img{border-radius:0;border-left:0;border-right:0}
}
@media print{
@page{margin:16mm 14mm}
html{font-size:10pt}
body{background:#fff;font-size:1rem;line-height:1.45}
main{max-width:none;margin:0;padding:0;border:0;box-shadow:none}
nav.toc{display:none}
a{color:inherit}
h1{font-size:18pt}
h2{font-size:14pt;margin-top:1.6rem}
h2,h3,figure.tbl figcaption,p:has(+pre),p:has(+div.math){break-after:avoid}
.table-wrap{overflow:visible;background:none}
table{font-size:8.5pt}
th,td{padding:.22rem .45rem}
figure,tr,pre{break-inside:avoid}
tbody tr:hover{background:none}
.long{min-width:0}
pre{white-space:pre-wrap;overflow-wrap:anywhere}
div.math{overflow:visible;break-inside:avoid}
figure{margin:1rem 0}
img{max-height:11cm;width:auto;border:0}
}
"""
