"""The Simulate tab's HTML (no viser): the status line, the energy table and the notes."""

from __future__ import annotations

import functools
import html
import math

from app.physics import ArmParams, energy
from app.simulation import (
    SimSettings,
    reference_of,
)
from app.views.controls import error_html as _plain_error_html

SIM_CSS = """
<style>
.rdl-sim{font-size:13px;line-height:1.35;color:#1d1d22;padding:2px 10px 6px 10px}
.rdl-sim table{width:100%;border-collapse:collapse}
.rdl-sim td{padding:1px 2px;white-space:nowrap}
.rdl-sim td.v{text-align:right;font-variant-numeric:tabular-nums;font-weight:600}
.rdl-sim .h{font-weight:600;margin:4px 0 2px 0;border-bottom:1px solid #d5d5db}
.rdl-sim .n{font-size:11.5px;color:#555;margin-top:3px;white-space:normal}
.rdl-sim .time{font-size:15px;font-weight:700;font-variant-numeric:tabular-nums}
.rdl-sim .st{float:right;font-size:12px;color:#555;margin-top:2px}
</style>
"""


def _num(value: float, digits: int = 4) -> str:
    text = f"{value:.{digits}f}"
    if text.lstrip("-").strip("0.") == "":
        text = text.lstrip("-")
    return text.replace("-", "−")


def _sci(value: float) -> str:
    if value == 0.0:
        return "0"
    return f"{value:.2e}".replace("-", "−")


def error_html(message: str) -> str:
    """The message box under a field, with units in the screen's style (N·m)."""
    return _plain_error_html(message.replace("N m", "N·m"))


def _start_note(settings: SimSettings) -> str:
    """What a reference mode does to the joint state: it starts on q_r(0), q̇_r(0)."""
    try:
        q, qd, _qdd = reference_of(settings).at_scalar(0.0)
    except (ValueError, ArithmeticError):
        return ""
    deg = 180.0 / math.pi
    return (
        '<div class="n" data-testid="sim-start-note" role="note"'
        f' data-q="{_attr([float(q[0]), float(q[1])])}"'
        f' data-qd="{_attr([float(qd[0]), float(qd[1])])}">'
        "<b>The run starts on the reference</b>: the sliders are set to θ1 = "
        f"{_num(float(q[0]) * deg, 1)}°, θ2 = {_num(float(q[1]) * deg, 1)}°, θ̇1 = "
        f"{_num(float(qd[0]), 3)} rad/s, θ̇2 = {_num(float(qd[1]), 3)} rad/s (q_r(0), q̇_r(0)).</div>"
    )


def _deg_text(value_rad: float) -> str:
    """An angle error in degrees: 4 decimals, or 3 significant digits when tiny."""
    value = value_rad * 180.0 / math.pi
    if value != 0.0 and abs(value) < 1e-3:
        return _sci(value)
    return _num(value, 4)


def _attr(value: object) -> str:
    return html.escape(repr(value), quote=True)


@functools.lru_cache(maxsize=16)
def _rest_energy(
    params: ArmParams, q: tuple[float, float], qd: tuple[float, float]
) -> tuple[float, float]:
    """(T, V) in J of the arm at rest in the playback sense (no run yet)."""
    return energy(params, q, qd)


@functools.lru_cache(maxsize=16)
def _energy_table(
    kinetic: float,
    potential: float,
    e0: float,
    work: float,
    scale: float,
    drift: float,
    balance: float,
    playing: bool = False,
) -> str:
    """The energy table (J) without its closing tag; the same numbers give the same
    string, so a lecture's followers share one rendering."""
    total = kinetic + potential
    rows = [
        ("kinetic T", "sim-energy-kinetic", kinetic, "J"),
        ("potential V", "sim-energy-potential", potential, "J"),
        ("total E = T + V", "sim-energy-total", total, "J"),
        ("E at t = 0, E₀", "sim-energy-initial", e0, "J"),
        ("motor work W = ∫ τ·q̇ dt", "sim-energy-work", work, "J"),
    ]
    body = "".join(
        f'<tr><td>{name}</td><td class="v" data-testid="{tid}" data-value="{_attr(v)}">'
        f"{_num(v)}</td><td>{unit}</td></tr>"
        for name, tid, v, unit in rows
    )
    body += (
        f'<tr><td>drift (E − E₀ − W) / E_ref</td><td class="v" data-testid="sim-energy-drift"'
        f' data-value="{_attr(drift)}" data-scale="{_attr(scale)}"'
        f' data-balance="{_attr(balance)}">{_sci(drift)}</td><td>(relative)</td></tr>'
    )
    if playing:  # the explanation is static: shown when paused
        return f'<div class="rdl-sim"><div class="h">Energy</div><table>{body}</table>'
    return (
        '<div class="rdl-sim"><div class="h">Energy</div>'
        f"<table>{body}</table>"
        f'<div class="n">E_ref = max(|E₀|, largest T so far) = {_num(scale)} J. '
        "V = 0 with both centroids level with joint 1. Exactly, E − E₀ = W; the "
        "drift is the numerical error of RK4 and of the integral W.</div>"
    )
