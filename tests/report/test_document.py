"""The document model renders the same content to Markdown and to self-contained HTML."""

from __future__ import annotations

import base64
from html.parser import HTMLParser
from pathlib import Path

import pytest

from imdob.report.document import (
    BulletList,
    Code,
    Heading,
    Image,
    Math,
    Paragraph,
    Table,
    to_html,
    to_markdown,
)
from imdob.report.sections.internal_model import internal_model_section
from imdob.scenario.model import load_scenario

# A 1x1 PNG, so the test needs no plotting library.
_PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg=="
)


class _Collector(HTMLParser):
    """Records tags and every attribute that could load something from outside."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.references: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        for name, value in attrs:
            if name in ("src", "href") and value is not None and not value.startswith("data:"):
                self.references.append(value)


@pytest.fixture
def blocks(tmp_path: Path) -> list:
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "dot.png").write_bytes(_PNG)
    return [
        Heading("Title <&>", 1),
        Paragraph("Some **bold** and `code` with a | pipe"),
        BulletList(("one", "two")),
        Table(("a", "b"), (("1", "x|y"),), caption="cap"),
        Image("figures/dot.png", "a dot"),
        Math(r"\frac{1}{1 - Q_\chi(s)}", '<math display="block"><mi>x</mi></math>'),
        Code("imdob report"),
    ]


def test_markdown_has_relative_image_links_and_escaped_pipes(blocks: list) -> None:
    md = to_markdown(blocks)
    assert "![a dot](figures/dot.png)" in md
    assert "| 1 | x\\|y |" in md
    assert "$$\n\\frac{1}{1 - Q_\\chi(s)}\n$$" in md
    assert md.startswith("# Title <&>\n")


def test_html_is_self_contained_and_escaped(blocks: list, tmp_path: Path) -> None:
    page = to_html(blocks, tmp_path, "t")
    parser = _Collector()
    parser.feed(page)
    parser.close()
    assert parser.references == []
    assert "img" in parser.tags and "table" in parser.tags
    assert base64.b64encode(_PNG).decode() in page
    assert "Title &lt;&amp;&gt;" in page
    assert "<strong>bold</strong>" in page and "<code>code</code>" in page
    assert "http" not in page.lower()


def test_html_shows_the_mathml_and_markdown_the_latex(tmp_path: Path) -> None:
    formula = Math(r"x^{2} < 1", '<math display="block"><msup><mi>x</mi><mn>2</mn></msup></math>')
    page = to_html([formula], tmp_path, "t")
    assert f'<div class="math">{formula.mathml}</div>' in page
    assert "<pre" not in page and "<script" not in page
    md = to_markdown([formula])
    assert "<math" not in md and "$$\nx^{2} < 1\n$$" in md


def test_the_internal_model_section_typesets_its_formulas(tmp_path: Path) -> None:
    """MathML in the HTML (``Q_chi`` as Q with subscript chi, no ASCII art in ``<pre>``), LaTeX
    in the Markdown, poles written ``2j``, never SymPy's ``2*I``."""
    section = internal_model_section(load_scenario(), {})
    (tmp_path / "figures").mkdir()
    for name, figure in section.figures.items():
        figure.savefig(tmp_path / "figures" / f"{name}.png", dpi=30)
    page = to_html(section.blocks, tmp_path, "t")
    md = to_markdown(section.blocks)
    formulas = [b for b in section.blocks if isinstance(b, Math)]
    assert len(formulas) == 3
    assert page.count('<div class="math"><math display="block">') == 3
    assert page.count("<msub><mi>Q</mi><mi>&#967;</mi></msub>") == 3  # Q with subscript chi
    assert "<pre" not in page and "Q(s)" not in page
    for formula in formulas:
        assert f"$$\n{formula.latex}\n$$" in md
        assert formula.latex.count(r"Q_{\chi}") == 1
    assert r"\left(s + 1000\right)^{7}" in md
    rows = next(b for b in section.blocks if isinstance(b, Table) and "multiplicity" in b.header)
    assert [r[0] for r in rows.rows] == ["0", "2j", "-2j", "3j", "-3j", "5j", "-5j"]
    assert "*I" not in md and "*I" not in page


def test_html_table_marks_numeric_and_long_text_columns(tmp_path: Path) -> None:
    long = "L proposed: coupled arm at q* = (0, 0.2618) rad"
    page = to_html([Table(("loop", "GM"), ((long, "0.47"), ("short", "-")))], tmp_path, "t")
    assert f'<td class="long">{long}</td><td class="num">0.47</td>' in page
    assert '<th class="long">loop</th><th class="num">GM</th>' in page
    assert '<td class="long">short</td>' in page  # the class is per column
