"""Inline links to a heading of the same document, in both renderings."""

from __future__ import annotations

import pytest

from imdob.report.document import Heading, Paragraph, Table, to_html, to_markdown

BLOCKS = [
    Heading("Report", 1),
    Paragraph("See [the scenario](#1. Scenario) and [section 2](#2. Digital (sampled))."),
    Heading("1. Scenario", 2),
    Table(("where",), (("[back](#1. Scenario)",),)),
    Heading("2. Digital (sampled)", 2),
]


def test_markdown_links_use_github_anchors(tmp_path) -> None:
    md = to_markdown(BLOCKS)
    # GitHub's anchors: lower case, punctuation dropped, spaces as hyphens
    assert "[the scenario](#1-scenario)" in md
    assert "[section 2](#2-digital-sampled)" in md
    assert "| [back](#1-scenario) |" in md


def test_html_links_reach_the_heading_ids(tmp_path) -> None:
    page = to_html(BLOCKS, tmp_path, "t")
    assert '<a href="#sec-1-scenario">the scenario</a>' in page
    assert '<a href="#sec-2-digital-sampled">section 2</a>' in page
    assert '<td><a href="#sec-1-scenario">back</a></td>' in page
    assert 'id="sec-1-scenario"' in page and 'id="sec-2-digital-sampled"' in page


def test_a_link_to_no_heading_is_refused(tmp_path) -> None:
    blocks = [Heading("1. Scenario", 2), Paragraph("[x](#2. Missing)")]
    for render in (to_markdown, lambda b: to_html(b, tmp_path, "t")):
        with pytest.raises(ValueError, match=r"'2\. Missing'"):
            render(blocks)
