"""The free-body tab's tables as HTML (no viser): every force and moment of eqs. 1
and 3 with its balance, and the vectors of an interpretation preset."""

from __future__ import annotations

import html
import math
from typing import Any

from app.features.fbd.model import (
    FBD_NAMES,
    FORCE_NAMES,
    FrameScales,
    _fmt,
    _norm,
    _sci1,
    _sub,
    _unit,
    _vector_colour,
    fbd_label,
)
from app.features.fbd.nodes import Point
from app.physics import LinkWrench
from app.physics.interpretation import (
    Interpretation,
)
from app.state import TERM_COLOURS, TERM_TITLES
from app.views.palette import (
    FBD_COLOURS,
)

# ------------------------------------------------------------------------ panels


def _vec_json(v: Any) -> str:
    """A 3-vector as a JSON array at full precision (what json.dumps writes, faster)."""
    x, y, z = (float(c) for c in v)
    return f"[{x!r}, {y!r}, {z!r}]"


def _residuals(w: LinkWrench) -> tuple[Point, Point]:
    """Sum of the forces, and of the moments about C_i, on link i's diagram (eqs. 1, 3)."""
    fi, fo, wt, fd = w.f_in.tolist(), w.f_out.tolist(), w.weight.tolist(), w.inertial_force.tolist()
    ni, no, nd = w.n_in.tolist(), w.n_out.tolist(), w.inertial_torque.tolist()
    pj, pe, pc = w.p_joint.tolist(), w.p_end.tolist(), w.p_com.tolist()
    force = (
        fi[0] + fo[0] + wt[0] + fd[0],
        fi[1] + fo[1] + wt[1] + fd[1],
        fi[2] + fo[2] + wt[2] + fd[2],
    )
    a = (pj[0] - pc[0], pj[1] - pc[1], pj[2] - pc[2])
    b = (pe[0] - pc[0], pe[1] - pc[1], pe[2] - pc[2])
    mx, my, mz = (
        ni[k]
        + no[k]
        + nd[k]
        + (a[(k + 1) % 3] * fi[(k + 2) % 3] - a[(k + 2) % 3] * fi[(k + 1) % 3])
        + (b[(k + 1) % 3] * fo[(k + 2) % 3] - b[(k + 2) % 3] * fo[(k + 1) % 3])
        for k in range(3)
    )
    return force, (mx, my, mz)


def _row_head(i: int, name: str) -> str:
    return (
        f"<tr data-testid=\"fbd{i}-{name}\" data-value='{{}}'><td>"
        f'<span style="color:{FBD_COLOURS[name]}">■</span> {html.escape(fbd_label(i, name))}</td>'
    )


_ROW_HEADS = {(i, name): _row_head(i, name) for i in (1, 2) for name in FBD_NAMES}
_LINK_HEADS = {
    i: f'<tr><th colspan="3" class="fbd-link">Link {i} (on C{_sub(i)})</th></tr>' for i in (1, 2)
}


def fbd_panel_html(links: tuple[LinkWrench, ...], scales: FrameScales) -> str:
    """The free-body panel: each vector with its world-frame value, and the balance check.

    Every vector has ``data-testid="fbd{i}-{name}"`` and ``data-value`` = its
    world-frame 3-vector as a JSON array at full precision.
    """
    rows = []
    for w in links:
        i = w.index
        rows.append(_LINK_HEADS.get(i) or f"<tr><th colspan='3'>Link {i}</th></tr>")
        for name in FBD_NAMES:
            x, y, z = getattr(w, name).tolist()
            head = _ROW_HEADS.get((i, name)) or _row_head(i, name)
            if name in FORCE_NAMES:
                shown = f"({_fmt(x)}, {_fmt(y)}) N"
                size = f"{_fmt(math.sqrt(x * x + y * y + z * z))} N"
            else:
                shown = f"z {_fmt(z)} N·m"
                size = "↺" if z > 0 else ("↻" if z < 0 else "")
            rows.append(
                head.format(f"[{x!r}, {y!r}, {z!r}]")
                + f'<td style="white-space:nowrap">{shown}</td><td>{size}</td></tr>'
            )
        force_res, moment_res = _residuals(w)
        ok = _norm(force_res) < 1e-9 and _norm(moment_res) < 1e-9
        rows.append(
            f"<tr data-testid=\"fbd{i}-balance\" data-force='{_vec_json(force_res)}'"
            f" data-moment='{_vec_json(moment_res)}' data-ok=\"{str(ok).lower()}\">"
            f"<td>balance</td><td>ΣF = {_sci1(_norm(force_res))} N</td>"
            f"<td>ΣM<sub>C{i}</sub> = {_sci1(_norm(moment_res))} N·m {'✓' if ok else '✗'}</td></tr>"
        )
    return (
        '<div class="fbd-panel" style="font-size:0.8em;padding:0.2em 0.6em">'
        f'<div data-testid="fbd-scale" data-newton-per-metre="{scales.newton_per_metre!r}"'
        f' data-newton-metre-per-quarter="{scales.newton_metre_per_quarter!r}">'
        f"Scale: {html.escape(scales.legend())}</div>"
        '<table style="width:100%;border-collapse:collapse">'
        + "".join(rows)
        + "</table><div>World frame: x right, y up; moments about +z, ↺ positive.</div></div>"
    )


def interp_panel_html(it: Interpretation, scales: FrameScales) -> str:
    """The interpretation panel: the preset's vectors and quantities, and each term check.

    A check row has ``data-testid="interp-check{k}"`` with ``data-built`` (the torque
    built from the vectors) and ``data-expected`` (the term from torque_terms).
    """
    parts = [
        '<div class="interp-panel" style="font-size:0.8em;padding:0.2em 0.6em"'
        f' data-testid="interp" data-preset="{html.escape(it.preset)}">',
        f"<b>{html.escape(it.title)}</b>",
    ]
    if not it.special_case:
        parts.append(
            "<div><i>The state is not the lecture's special case for this term; the vectors"
            " show this term's share only.</i></div>"
        )
    parts.append('<table style="width:100%;border-collapse:collapse">')
    for v in it.vectors:
        colour = _vector_colour(v)
        if v.kind in ("moment", "angular_velocity"):
            shown = f"z {_fmt(v.vector[2])} {_unit(v.unit)}"
        else:
            shown = f"({_fmt(v.vector[0])}, {_fmt(v.vector[1])}) {_unit(v.unit)}"
        parts.append(
            f"<tr data-testid=\"interp-{html.escape(v.key)}\" data-value='{_vec_json(v.vector)}'"
            f" data-point='{_vec_json(v.point)}'>"
            f'<td><span style="color:{colour}">■</span> {html.escape(v.label)}'
            f' <span style="opacity:0.75">{html.escape(v.description)}</span></td>'
            f'<td style="white-space:nowrap">{shown}</td></tr>'
        )
    for label, value, unit in it.quantities:
        parts.append(
            f"<tr><td>{html.escape(label)}</td>"
            f'<td style="white-space:nowrap">{_fmt(value)} {_unit(unit)}</td></tr>'
        )
    parts.append("</table>")
    parts.append('<table style="width:100%;border-collapse:collapse;margin-top:0.3em">')
    parts.append("<tr><th>joint</th><th>built from vectors</th><th>torque_terms</th></tr>")
    for k, c in enumerate(it.checks):
        agree = abs(c.difference) <= 1e-9 * max(1.0, abs(c.expected))
        term = TERM_TITLES.get(c.term, c.term)
        parts.append(
            f'<tr data-testid="interp-check{k}" data-joint="{c.joint}"'
            f' data-term="{html.escape(c.term)}" data-built="{c.built!r}"'
            f' data-expected="{c.expected!r}" data-agree="{str(agree).lower()}">'
            f'<td>τ{_sub(c.joint)} <span style="color:{TERM_COLOURS[c.term]}">{term}</span>'
            f" {html.escape(c.symbol)}</td>"
            f"<td>{_fmt(c.built)} N·m</td><td>{_fmt(c.expected)} N·m {'✓' if agree else '✗'}</td>"
            "</tr>"
            f'<tr><td colspan="3" style="opacity:0.75">{html.escape(c.construction)}</td></tr>'
        )
    parts.append("</table>")
    parts.append(f"<div>Scale: {html.escape(scales.legend())}; lengths r drawn true size.</div>")
    parts.append("</div>")
    return "".join(parts)
