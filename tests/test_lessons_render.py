"""Lesson text to HTML: Markdown subset, LaTeX to MathML on the server, and escaping."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from app.features.lessons.render import RenderError, math_html, render_markdown


def test_paragraphs_lists_headings_and_emphasis() -> None:
    html = render_markdown(
        "# Heading\nFirst *soft* and **strong** and `code`.\n\n- one\n- two\n  more\n\n1. a\n2. b"
    )
    assert html.startswith("<h4")
    assert "<em>soft</em>" in html and "<strong>strong</strong>" in html
    assert "<code>code</code>" in html
    assert html.count("<li>") == 4 and "<li>two more</li>" in html
    assert "<ul" in html and "<ol" in html


def test_text_is_escaped() -> None:
    html = render_markdown('A <script>alert("x")</script> & <b>b</b>')
    assert "<script>" not in html and "&lt;script&gt;" in html and "&amp;" in html


def test_inline_and_display_math_become_mathml() -> None:
    html = render_markdown("Inline $\\tau_1$ and\n\n$$H\\ddot q + C + G = \\tau$$\n\nafter \\$5.")
    assert '<math xmlns="http://www.w3.org/1998/Math/MathML" display="inline">' in html
    assert 'display="block"' in html
    assert "$5." in html  # an escaped dollar is a dollar


def test_mathml_is_well_formed_xml() -> None:
    mathml = math_html(r"\begin{bmatrix} I_{xx} & -I_{xy} \\ -I_{xy} & I_{yy} \end{bmatrix}")
    root = ET.fromstring(mathml)
    assert root.tag.endswith("math")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("$x", "no closing '$'"),
        ("$$x", "no closing '$$'"),
        ("$\\frac{a$", "never closed"),
        ("$a}$", "without a matching"),
        ("$\\nosuchcommand{x}$", "unknown command \\nosuchcommand"),
        ("$\\text{<script>alert(1)</script>}$", "<script>, not allowed"),
        ("$\\text{<img src=x onerror=alert(1)>}$", "malformed MathML"),
        ("{{cf:H12}}", "not available"),
        ("{{ cf : }}", "malformed"),
    ],
)
def test_bad_text_raises_a_named_error(text: str, fragment: str) -> None:
    with pytest.raises(RenderError) as info:
        render_markdown(text)
    assert fragment in str(info.value)


def test_directives_are_resolved_with_their_label() -> None:
    html = render_markdown("Before {{cf:H12}} after", lambda kind, arg: ("H_{12} = x", "12c"))
    assert "(12c)" in html and "rdl-eq-label" in html
    assert html.index("Before") < html.index("(12c)") < html.index("after")


def test_nested_latex_braces_are_not_directives() -> None:
    html = render_markdown(r"$\dot{\mathbf{v}}_{c1}$ and $\frac{{a}}{b}$")
    assert html.count("<math") == 2


def test_conversion_is_cached() -> None:
    math_html.cache_clear()
    math_html(r"\theta_2")
    math_html(r"\theta_2")
    info = math_html.cache_info()
    assert info.hits == 1 and info.misses == 1


def test_matrix_brackets_are_drawn_by_css_not_a_math_font() -> None:
    html = math_html(
        r"\begin{bmatrix} a \\ b \end{bmatrix} + \left(\begin{matrix} c \\ d \end{matrix}\right)"
    )
    assert html.count('<mtable class="rdl-mat-sq">') == 1
    assert html.count('<mtable class="rdl-mat-rd">') == 1
    assert "&#x0005B;" not in html and "[" not in html and "(" not in html


def test_bold_symbols_use_unicode_bold_letters() -> None:
    html = math_html(r"\boldsymbol{\omega} \times (\mathbf{I}\,\boldsymbol{\omega})")
    assert html.count("\U0001d74e") == 2  # MATHEMATICAL BOLD ITALIC SMALL OMEGA
    assert 'mathvariant="bold-italic"' not in html
