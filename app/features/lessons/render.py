"""Lesson text to HTML: a small Markdown subset with LaTeX math turned into MathML.

The viser client has no math renderer, so math is converted on the server with
latex2mathml and shown through ``gui.add_html``; browsers draw MathML natively.
Everything that is not math is passed through ``html.escape``. The MathML that
latex2mathml produces is parsed again and checked against a whitelist of
elements and attributes (latex2mathml copies ``\\text{...}`` verbatim, so a
``<script>`` inside it would otherwise reach the page).

Supported Markdown: paragraphs (blank-line separated), ``#``/``##``/``###``
headings, ``-`` or ``*`` bullet lists, ``1.`` numbered lists, ``**bold**``,
``*italic*``, ```code```, ``$inline math$``, ``$$display math$$`` and ``\\$``
for a literal dollar sign. Directives ``{{kind:arg}}`` are replaced by display
math that a resolver supplies (the loader uses them for equations taken from
the physics core) and carry the lecture's equation label.
"""

from __future__ import annotations

import html
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable
from functools import lru_cache

from latex2mathml.converter import convert as _latex_to_mathml

__all__ = ["MATRIX_CSS", "RenderError", "math_html", "render_inline", "render_markdown"]

DirectiveResolver = Callable[[str, str], tuple[str, str]]
"""(kind, arg) -> (latex, label). Raises RenderError for an unknown directive."""


class RenderError(ValueError):
    """Lesson text that cannot be rendered; the message says what and where."""


_MATHML_NS = "{http://www.w3.org/1998/Math/MathML}"
_MATHML_ELEMENTS = frozenset(
    {
        "math",
        "mrow",
        "mi",
        "mn",
        "mo",
        "ms",
        "mtext",
        "mspace",
        "msub",
        "msup",
        "msubsup",
        "munder",
        "mover",
        "munderover",
        "mfrac",
        "msqrt",
        "mroot",
        "mstyle",
        "mtable",
        "mtr",
        "mtd",
        "mpadded",
        "mphantom",
        "menclose",
        "merror",
        "mfenced",
        "semantics",
        "annotation",
    }
)
_MATHML_ATTRIBUTES = frozenset(
    {
        "display",
        "mathvariant",
        "stretchy",
        "fence",
        "form",
        "width",
        "height",
        "depth",
        "columnalign",
        "rowalign",
        "columnspacing",
        "rowspacing",
        "columnlines",
        "rowlines",
        "frame",
        "separator",
        "accent",
        "accentunder",
        "movablelimits",
        "lspace",
        "rspace",
        "minsize",
        "maxsize",
        "symmetric",
        "largeop",
        "linethickness",
        "displaystyle",
        "scriptlevel",
        "notation",
        "open",
        "close",
        "separators",
        "encoding",
    }
)
_UNKNOWN_COMMAND = re.compile(r"\\[A-Za-z]+")
_MATHRM_LETTER = re.compile(r"\\mathrm\{([A-Za-z])\}")

_STYLE_BLOCK_MATH = "margin:0.45em 0;overflow-x:auto;overflow-y:hidden;"


@lru_cache(maxsize=4096)
def math_html(latex: str, display: bool = False) -> str:
    """LaTeX to a sanitised MathML string (cached); raises RenderError when it fails."""
    _check_braces(latex)
    # latex2mathml drops the upright style of a one-letter \mathrm{m}: use \text{m}.
    latex = _MATHRM_LETTER.sub(r"\\text{\1}", latex)
    try:
        mathml = _latex_to_mathml(latex, display="block" if display else "inline")
    except Exception as exc:  # latex2mathml raises many private exception types
        detail = str(exc) or type(exc).__name__
        raise RenderError(f"math ${_short(latex)}$ could not be converted ({detail})") from exc
    _check_mathml(mathml, latex)
    return _bold_letters(_matrix_brackets(mathml))


_MATRIX = re.compile(
    r"<mo[^>]*>(&#x0005B;|&#x00028;|\[|\()</mo><mtable>((?:(?!<mtable).)*?)</mtable>"
    r"<mo[^>]*>(?:&#x0005D;|&#x00029;|\]|\))</mo>",
    re.DOTALL,
)

MATRIX_CSS = (
    "<style>"
    "mtable.rdl-mat-sq,mtable.rdl-mat-rd{border-left:1.4px solid currentColor;"
    "border-right:1.4px solid currentColor;padding:0 0.25em;margin:0 0.1em}"
    "mtable.rdl-mat-sq{background:"
    "linear-gradient(currentColor,currentColor) left top/0.3em 1.4px no-repeat,"
    "linear-gradient(currentColor,currentColor) left bottom/0.3em 1.4px no-repeat,"
    "linear-gradient(currentColor,currentColor) right top/0.3em 1.4px no-repeat,"
    "linear-gradient(currentColor,currentColor) right bottom/0.3em 1.4px no-repeat}"
    "mtable.rdl-mat-rd{border-radius:0.55em/1.2em}"
    "</style>"
)
"""CSS that draws matrix brackets (put it once on the page that shows lesson math)."""


_STYLED_MI = re.compile(r'<mi mathvariant="(bold|bold-italic)">(&#x[0-9A-Fa-f]+;|[A-Za-z])</mi>')
# First code point of each alphabet in Unicode's Mathematical Alphanumeric Symbols.
_ALPHABETS = {
    "bold": {"A": 0x1D400, "a": 0x1D41A, "Α": 0x1D6A8, "α": 0x1D6C2},
    "bold-italic": {"A": 0x1D468, "a": 0x1D482, "Α": 0x1D71C, "α": 0x1D736},
}


def _styled(char: str, style: str) -> str | None:
    code = ord(char)
    table = _ALPHABETS[style]
    for first, size in (("A", 26), ("a", 26), ("Α", 25), ("α", 25)):
        start = ord(first)
        if start <= code < start + size:
            return chr(table[first] + code - start)
    return None


def _bold_letters(mathml: str) -> str:
    """Browsers ignore mathvariant="bold" on <mi>: use the bold letters of Unicode instead
    (\\boldsymbol{\\omega} would otherwise show a plain omega)."""

    def repl(m: re.Match[str]) -> str:
        raw = m.group(2)
        char = chr(int(raw[3:-1], 16)) if raw.startswith("&#x") else raw
        styled = _styled(char, m.group(1))
        return m.group(0) if styled is None else f"<mi>{styled}</mi>"

    return _STYLED_MI.sub(repl, mathml)


def _matrix_brackets(mathml: str) -> str:
    """Draw bmatrix/pmatrix brackets as CSS borders round the table (see MATRIX_CSS):
    a stretched bracket glyph needs a math font, which many computers lack."""

    def repl(m: re.Match[str]) -> str:
        kind = "sq" if m.group(1) in ("&#x0005B;", "[") else "rd"
        return f'<mtable class="rdl-mat-{kind}">{m.group(2)}</mtable>'

    return _MATRIX.sub(repl, mathml)


def _check_braces(latex: str) -> None:
    depth = 0
    for match in re.finditer(r"\\.|[{}]", latex):
        token = match.group(0)
        if token == "{":
            depth += 1
        elif token == "}":
            depth -= 1
            if depth < 0:
                raise RenderError(f"math ${_short(latex)}$ has a '}}' without a matching '{{'")
    if depth:
        raise RenderError(f"math ${_short(latex)}$ has a '{{' that is never closed")


def _short(latex: str) -> str:
    return latex if len(latex) <= 60 else latex[:57] + "..."


def _check_mathml(mathml: str, latex: str) -> None:
    try:
        root = ET.fromstring(mathml)
    except ET.ParseError as exc:
        raise RenderError(f"math ${_short(latex)}$ gave malformed MathML ({exc})") from exc
    for element in root.iter():
        tag = element.tag
        local = tag[len(_MATHML_NS) :] if tag.startswith(_MATHML_NS) else tag
        if local not in _MATHML_ELEMENTS:
            raise RenderError(f"math ${_short(latex)}$ contains markup <{local}>, not allowed")
        for attr in element.attrib:
            if attr not in _MATHML_ATTRIBUTES and attr != "xmlns":
                raise RenderError(
                    f"math ${_short(latex)}$ contains the attribute {attr!r}, not allowed"
                )
        for text in (element.text, element.tail):
            if text and (m := _UNKNOWN_COMMAND.search(text)):
                raise RenderError(f"math ${_short(latex)}$ uses an unknown command {m.group(0)}")


# --------------------------------------------------------------------------- inline


_INLINE = re.compile(
    r"""
    (?P<esc>\\\$)
  | \$(?P<math>(?:\\\$|[^$])+?)\$
  | `(?P<code>[^`]+)`
  | \*\*(?P<bold>.+?)\*\*
  | (?<![\w*])\*(?P<em>[^*\s](?:[^*]*[^*\s])?)\*(?![\w*])
    """,
    re.VERBOSE | re.DOTALL,
)


def _inline(text: str) -> str:
    """Escape plain text and render the inline constructs."""
    out: list[str] = []
    pos = 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos : m.start()]))
        if m.group("esc"):
            out.append("$")
        elif m.group("math") is not None:
            out.append(math_html(m.group("math").strip(), display=False))
        elif m.group("code") is not None:
            out.append("<code>" + html.escape(m.group("code")) + "</code>")
        elif m.group("bold") is not None:
            out.append("<strong>" + _inline(m.group("bold")) + "</strong>")
        else:
            out.append("<em>" + _inline(m.group("em")) + "</em>")
        pos = m.end()
    rest = text[pos:]
    if "$" in rest.replace("\\$", ""):
        raise RenderError("a '$' has no closing '$' (write \\$ for a dollar sign)")
    out.append(html.escape(rest.replace("\\$", "$")))
    return "".join(out)


# --------------------------------------------------------------------------- blocks

_DISPLAY = re.compile(r"\$\$(.+?)\$\$", re.DOTALL)
_DIRECTIVE = re.compile(r"\{\{\s*([a-z_]+)\s*:\s*([^{}\s]+)\s*\}\}")
_DIRECTIVE_START = re.compile(r"\{\{\s*[a-z_]+\s*:")
_BULLET = re.compile(r"^\s*[-*]\s+(.*)$")
_NUMBERED = re.compile(r"^\s*\d+[.)]\s+(.*)$")
_HEADING = re.compile(r"^(#{1,3})\s+(.*)$")


def _display_block(latex: str, label: str = "") -> str:
    body = math_html(latex.strip(), display=True)
    if not label:
        return f'<div class="rdl-eq" style="{_STYLE_BLOCK_MATH}">{body}</div>'
    tag = html.escape(f"({label})")
    return (
        '<div class="rdl-eq" style="margin:0.45em 0;display:flex;align-items:center;">'
        f'<div style="flex:1;min-width:0;overflow-x:auto;overflow-y:hidden;">{body}</div>'
        f'<span class="rdl-eq-label" style="flex:none;margin-left:0.6em;color:#555;">{tag}</span>'
        "</div>"
    )


def _paragraphs(text: str) -> list[str]:
    out: list[str] = []
    for chunk in re.split(r"\n\s*\n", text):
        lines = [line.rstrip() for line in chunk.strip("\n").splitlines() if line.strip()]
        if not lines:
            continue
        out.append(_block(lines))
    return out


def _block(lines: list[str]) -> str:
    if m := _HEADING.match(lines[0].strip()):
        level = len(m.group(1)) + 3  # h4..h6 inside a side panel
        head = f'<h{level} style="margin:0.6em 0 0.3em 0;">{_inline(m.group(2))}</h{level}>'
        return head + (_block(lines[1:]) if len(lines) > 1 else "")
    for pattern, tag in ((_BULLET, "ul"), (_NUMBERED, "ol")):
        if pattern.match(lines[0]):
            items: list[list[str]] = []
            for line in lines:
                m = pattern.match(line)
                if m:
                    items.append([m.group(1)])
                elif items:
                    items[-1].append(line.strip())  # continuation of the previous item
            body = "".join("<li>" + _inline(" ".join(item)) + "</li>" for item in items)
            return f'<{tag} style="margin:0.3em 0;padding-left:1.4em;">{body}</{tag}>'
    text = " ".join(line.strip() for line in lines)
    return f'<p style="margin:0.4em 0;">{_inline(text)}</p>'


def render_markdown(text: str, resolve: DirectiveResolver | None = None) -> str:
    """Render lesson text to an HTML fragment; raises RenderError naming the problem."""
    parts: list[str] = []
    pieces = _DIRECTIVE.split(text)
    # split() gives [text, kind, arg, text, kind, arg, ..., text]
    for index in range(0, len(pieces), 3):
        segment = pieces[index]
        if _DIRECTIVE_START.search(segment):
            raise RenderError("a '{{...}}' directive is malformed (write {{kind:argument}})")
        _render_segment(segment, parts)
        if index + 2 < len(pieces):
            kind, arg = pieces[index + 1], pieces[index + 2]
            if resolve is None:
                raise RenderError(f"the directive {{{{{kind}:{arg}}}}} is not available here")
            latex, label = resolve(kind, arg)
            parts.append(_display_block(latex, label))
    return "".join(parts)


def _render_segment(text: str, parts: list[str]) -> None:
    pos = 0
    for m in _DISPLAY.finditer(text):
        parts.extend(_paragraphs(text[pos : m.start()]))
        parts.append(_display_block(m.group(1)))
        pos = m.end()
    rest = text[pos:]
    if "$$" in rest:
        raise RenderError("a '$$' display formula has no closing '$$'")
    parts.extend(_paragraphs(rest))


def render_inline(text: str) -> str:
    """One line of lesson text (a choice label): inline Markdown and $math$, no blocks."""
    if "\n\n" in text.strip() or "$$" in text or _DIRECTIVE_START.search(text):
        raise RenderError("a label must be one line of text (no $$...$$, no {{...}})")
    return _inline(" ".join(text.split()))
