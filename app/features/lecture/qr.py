"""A QR code of the student URL, as inline SVG for the presenter's panel.

The ``qrcode`` package computes the module matrix; the SVG is drawn here, one
rectangle per horizontal run of dark modules, with a white quiet zone so phone
cameras read it off a projector.
"""

from __future__ import annotations

import html

__all__ = ["qr_matrix", "qr_svg"]

_QUIET = 4  # modules of white border (the standard's minimum)


def qr_matrix(data: str) -> list[list[bool]]:
    """The QR modules of ``data`` (True = dark), without the quiet zone."""
    import qrcode
    from qrcode.constants import ERROR_CORRECT_M

    code = qrcode.QRCode(error_correction=ERROR_CORRECT_M, border=0)
    code.add_data(data)
    code.make(fit=True)
    return [[bool(cell) for cell in row] for row in code.get_matrix()]


def qr_svg(data: str, *, size_px: int = 180, label: str | None = None) -> str:
    """Inline ``<svg>`` of the QR code of ``data``; ``label`` is the accessible name."""
    matrix = qr_matrix(data)
    n = len(matrix)
    total = n + 2 * _QUIET
    runs = []
    for y, row in enumerate(matrix):
        x = 0
        while x < n:
            if not row[x]:
                x += 1
                continue
            start = x
            while x < n and row[x]:
                x += 1
            runs.append(f"M{start + _QUIET} {y + _QUIET}h{x - start}v1h-{x - start}z")
    title = html.escape(label if label is not None else data)
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {total} {total}" '
        f'width="{size_px}" height="{size_px}" shape-rendering="crispEdges" role="img" '
        f'aria-label="{title}" data-testid="student-qr" data-modules="{n}">'
        f"<title>{title}</title>"
        f'<rect width="{total}" height="{total}" fill="#ffffff"/>'
        f'<path fill="#000000" d="{"".join(runs)}"/></svg>'
    )
