"""``FbdView``: the free-body and interpretation drawings of one browser, in 3D."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from app.features.fbd.model import (
    _ARC_RADIUS,
    _ARC_START,
    _DEFAULT_M_PER_PX,
    _EXPLODE_GAP,
    _LABEL_FONT_SCALE,
    _LAYOUT_MARGIN,
    _LEGEND_BAR,
    _Z_LIFT,
    EXPLODED_OPTION,
    FBD_MODE,
    FORCE_NAMES,
    MOMENT_NAMES,
    FrameScales,
    _fmt,
    _hidden,
    _norm,
    _unit,
    _vector_colour,
    fbd_label,
    frame_scales,
    preset_of_mode,
)
from app.features.fbd.nodes import (
    Point,
    _Arc,
    _Arrow,
    _free_angle,
    _head_boxes,
    _Labelled,
    _LinkGhost,
    _node_items,
    _Tag,
)
from app.features.fbd.panel_html import fbd_panel_html, interp_panel_html
from app.physics import ArmParams, LinkWrench
from app.physics.interpretation import (
    Interpretation,
    InterpVector,
    interpret,
)
from app.state import ArmState, Derived
from app.views.arrows import (
    label_box,
    layout_labels,
    nice_ceil,
    rotate_z,
    wxyz_about_z,
)
from app.views.palette import (
    FBD_COLOURS,
)
from app.views.scene import C_LABEL_SIDE_M, LINK1, LINK2, arm_label_places
from app.viser_compat import node_props, scene_handles


class FbdView:
    """The free-body and interpretation drawings for one browser.

    ``update(state, derived, previous)`` reads ``state.view.mode``: ``"fbd"`` shows
    the free-body diagrams, ``"interpretation:<preset>"`` the preset's vectors, and
    any other mode hides both (and costs nothing). ``fbd_html`` and ``interp_html``
    hold the latest panel HTML for the GUI part of the feature. ``reach`` (m) sets
    the size of heads, arcs and gaps; the arrows' lengths follow the scales.
    """

    def __init__(self, scene: viser.SceneApi, reach: float = 1.4, camera: Any = None) -> None:
        self.scene = scene
        self.camera = camera
        self.px_scale = 1.0  # the camera's pixels per CSS pixel (app.views.framing sets it)
        self.size = reach
        self.root = scene.add_frame("/fbd", show_axes=False, visible=False)
        self.interp_root = scene.add_frame("/interp", show_axes=False, visible=False)
        self.link_frames: list[viser.FrameHandle] = []
        self._frame_poses: list[tuple[Point, tuple[float, float, float, float]] | None] = [
            None,
            None,
        ]
        self.arrows: dict[str, _Arrow] = {}
        self.arcs: dict[str, _Arc] = {}
        self.tags: list[_Tag] = []
        self._arm_tags_hidden = False
        for i in (1, 2):
            base = f"/fbd/link{i}"
            self.link_frames.append(scene.add_frame(base, show_axes=False))
            if i == 2:  # only link 2 moves when exploded; link 1 stays on the arm's link 1
                self.ghost = _LinkGhost(scene, f"{base}/ghost", i, reach)
            self.tags.append(_Tag(scene, f"{base}/c_tag", f"C{i}"))
            for name in FORCE_NAMES:
                path = f"{base}/{name}"
                self.arrows[path] = _Arrow(scene, path, FBD_COLOURS[name], reach)
            for name in MOMENT_NAMES:
                path = f"{base}/{name}"
                self.arcs[path] = _Arc(
                    scene, path, FBD_COLOURS[name], reach, _ARC_RADIUS[name] * reach
                )
        self.interp_tags = [_Tag(scene, f"/interp/c{i}_tag", f"C{i}") for i in (1, 2)]
        self.legend = _Arrow(scene, "/fbd/legend", "#000000", reach)
        self.interp_legend = _Arrow(scene, "/interp/legend", "#000000", reach)
        self._interp_nodes: dict[str, dict[str, _Arrow | _Arc]] = {}
        self._last: tuple[ArmState, Derived] | None = None
        self._params: ArmParams | None = None
        self._mode: str | None = None
        self._drawn_key: tuple[Any, ...] | None = None
        self._exploded: bool | None = None
        self.scales = FrameScales(1.0, 1.0)
        self.interp_scales = FrameScales(1.0, 1.0)
        self.fbd_html = ""
        self.interp_html = ""
        self.interpretation: Interpretation | None = None

    def node(self, path: str) -> Any:
        """The viser handle drawn at scene path ``path`` (e.g. "/fbd/link1/f_in")."""
        if path in self.arrows:
            return self.arrows[path].node
        if path in self.arcs:
            return self.arcs[path].node
        parts = path.split("/")
        if len(parts) == 4 and parts[1] == "interp" and parts[2] in self._interp_nodes:
            return self._interp_nodes[parts[2]][parts[3]].node
        raise KeyError(path)

    def label(self, path: str) -> Any:
        """The label handle of the arrow or arc at ``path``."""
        if path in self.arrows:
            return self.arrows[path].label
        if path in self.arcs:
            return self.arcs[path].label
        parts = path.split("/")
        return self._interp_nodes[parts[2]][parts[3]].label

    def drawn_items(self) -> list[tuple[str, list[Point], tuple[Point, str, str, float] | None]]:
        """What this view shows now, in world coordinates, for framing the camera:
        (path, points of the arrow or arc, (label position, anchor, text, font scale)).

        Nothing while neither drawing is shown.
        """
        out: list[tuple[str, list[Point], tuple[Point, str, str, float] | None]] = []
        mode = self._mode or ""
        preset = preset_of_mode(mode)
        if mode == FBD_MODE:
            for k in (0, 1):
                pose = self._frame_poses[k]
                if pose is None:
                    continue
                origin, wxyz = pose
                angle = 2.0 * math.atan2(wxyz[3], wxyz[0])
                base = f"/fbd/link{k + 1}/"
                nodes: list[tuple[str, _Arrow | _Arc]] = [
                    (path, arrow) for path, arrow in self.arrows.items() if path.startswith(base)
                ]
                nodes += [(path, arc) for path, arc in self.arcs.items() if path.startswith(base)]
                for path, node in nodes:
                    out += _node_items(path, node, origin, angle)
                tag = self.tags[k]
                if tag._visible is True and tag._sent_pos is not None:
                    c, s = math.cos(angle), math.sin(angle)
                    x, y, z = tag._sent_pos
                    at = (origin[0] + c * x - s * y, origin[1] + s * x + c * y, origin[2] + z)
                    out.append((base + "c_tag", [], (at, tag.anchor, tag.text, self._tag_font())))
            out += _node_items("/fbd/legend", self.legend, (0.0, 0.0, 0.0), 0.0)
        elif preset is not None:
            for key, node in self._interp_nodes.get(preset, {}).items():
                out += _node_items(f"/interp/{preset}/{key}", node, (0.0, 0.0, 0.0), 0.0)
            for i, tag in enumerate(self.interp_tags, start=1):
                if tag._visible is True and tag._sent_pos is not None:
                    label = (tag._sent_pos, tag.anchor, tag.text, self._tag_font())
                    out.append((f"/interp/c{i}_tag", [], label))
            out += _node_items("/interp/legend", self.interp_legend, (0.0, 0.0, 0.0), 0.0)
        return out

    def frame_items(self) -> list[tuple[Point, str, str, float, tuple[float, float]]]:
        """Every label shown, for framing the camera: (the place it was proposed, before
        the layout moved it, in the world; anchor; text; font scale; the layout's move
        in CSS pixels, x right and y up).

        The move is what the layout found at the camera it was made for; as pixels it
        does not grow when the camera zooms out (in metres it would, and framing for
        it would zoom out further: the labels crowd more the smaller the arm).
        """
        out = []
        for path, _points, label in self.drawn_items():
            if label is None:
                continue
            node = self._labelled(path)
            if node is None or node.m_per_px <= 0.0:
                out.append((label[0], label[1], label[2], label[3], (0.0, 0.0)))
                continue
            (x, y, z), anchor, text, font = label
            angle = self._frame_angle(path)
            sx, sy, _ = rotate_z(angle, node.shift)
            px = (sx / node.m_per_px, sy / node.m_per_px)
            out.append(((x - sx, y - sy, z), anchor, text, font, px))
        return out

    def _labelled(self, path: str) -> _Labelled | None:
        if path in self.arrows:
            return self.arrows[path]
        if path in self.arcs:
            return self.arcs[path]
        if path.endswith("c_tag") and path.startswith("/fbd/link"):
            return self.tags[int(path[len("/fbd/link")]) - 1]
        if path.startswith("/interp/c") and path.endswith("_tag"):
            return self.interp_tags[int(path[len("/interp/c")]) - 1]
        parts = path.split("/")
        if len(parts) == 4 and parts[1] == "interp":
            return self._interp_nodes.get(parts[2], {}).get(parts[3])
        return None

    def _frame_angle(self, path: str) -> float:
        """The turn of the frame a node at ``path`` is drawn in (its parent link's)."""
        for k in (0, 1):
            if path.startswith(f"/fbd/link{k + 1}/"):
                pose = self._frame_poses[k]
                if pose is not None:
                    return 2.0 * math.atan2(pose[1][3], pose[1][0])
        return 0.0

    # -------------------------------------------------------------- geometry

    def _fit(self, p: ArmParams) -> None:
        if p == self._params:
            return
        self._params = p
        self.ghost.fit(p.l2, p.lc2)
        for i, (length, lc) in ((1, (p.l1, p.lc1)), (2, (p.l2, p.lc2))):
            base = f"/fbd/link{i}"
            self.arcs[f"{base}/n_in"].place((0.0, 0.0, _Z_LIFT), _ARC_START["n_in"])
            self.arcs[f"{base}/n_out"].place((length, 0.0, _Z_LIFT), _ARC_START["n_out"])
            self.arcs[f"{base}/inertial_torque"].place(
                (lc, 0.0, _Z_LIFT), _ARC_START["inertial_torque"]
            )

    # -------------------------------------------------------------- updates

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None = None) -> None:
        """Redraw for this state; a no-op while the mode shows neither drawing."""
        self._last = (state, derived)
        mode = state.view.mode
        preset = preset_of_mode(mode)
        show_fbd = mode == FBD_MODE
        key = (mode, state.q, state.qd, state.qdd, state.params, state.view.option(EXPLODED_OPTION))
        if previous is not None and key == self._drawn_key:
            return  # e.g. a term toggle: nothing this view draws has changed
        self._drawn_key = key
        if mode != self._mode:
            self.root.visible = show_fbd
            self._hide_arm_tags(show_fbd or preset is not None)
            self.interp_root.visible = preset is not None
            for name, nodes in self._interp_nodes.items():
                if name != preset:
                    for node in nodes.values():
                        node.hide()
            self._mode = mode
        if show_fbd:
            self._update_fbd(state, derived)
        elif preset is not None:
            self._update_interp(preset, state, derived)

    def relayout(self) -> bool:
        """Lay the labels out again for the camera as it is now (the view framer moved
        it); False while neither drawing is shown."""
        last = self._last
        if last is None or not self.drawn_items():
            return False
        self._drawn_key = None
        self.update(last[0], last[1], None)
        return True

    def _hide_arm_tags(self, hide: bool) -> None:
        """Hide (or show again) the arm view's C1 and C2 labels: the tags replace them."""
        if hide == self._arm_tags_hidden:
            return
        handles = scene_handles(self.scene)
        for path in (f"{LINK1}/c1_label", f"{LINK2}/c2_label"):
            handle = handles.get(path)
            if handle is not None:
                handle.visible = not hide
        self._arm_tags_hidden = hide

    def _update_fbd(self, state: ArmState, derived: Derived) -> None:
        p = state.params
        self._fit(p)
        links = derived.links
        max_f = max(_norm(getattr(w, n)) for w in links for n in FORCE_NAMES)
        max_m = max(abs(float(getattr(w, n)[2])) for w in links for n in MOMENT_NAMES)
        scales = frame_scales(max_f, max_m, p.l1 + p.l2)  # lengths follow the arm's reach
        self.scales = scales
        exploded = bool(state.view.option(EXPLODED_OPTION, False))
        if exploded != self._exploded:
            self.ghost.root.visible = exploded
            self._exploded = exploded
        per_metre = 1.0 / scales.newton_per_metre
        frames: list[tuple[Point, float]] = []
        for k, w in enumerate(links):
            i = k + 1
            phi = derived.phi[k]
            origin = (float(w.p_joint[0]), float(w.p_joint[1]), 0.0)
            if exploded and i == 2:
                gap = _EXPLODE_GAP * (p.l1 + p.l2)
                origin = (origin[0] + gap * math.cos(phi), origin[1] + gap * math.sin(phi), 0.0)
            pose = (origin, wxyz_about_z(phi))
            if pose != self._frame_poses[k]:
                frame = self.link_frames[k]
                frame.position, frame.wxyz = pose
                self._frame_poses[k] = pose
            length, lc = (p.l1, p.lc1) if i == 1 else (p.l2, p.lc2)
            tails = {
                "f_in": (0.0, 0.0, _Z_LIFT),
                "f_out": (length, 0.0, _Z_LIFT),
                "weight": (lc, 0.0, _Z_LIFT),
                "inertial_force": (lc, 0.0, _Z_LIFT),
            }
            base = f"/fbd/link{i}"
            for name in FORCE_NAMES:
                v = getattr(w, name)
                arrow = self.arrows[f"{base}/{name}"]
                mag = _norm(v)
                if _hidden(mag, max_f):
                    arrow.hide()
                    continue
                vx, vy = float(v[0]), float(v[1])
                local = rotate_z(-phi, (vx * per_metre, vy * per_metre, 0.0))
                arrow.draw(tails[name], local, f"{fbd_label(i, name)} {_fmt(mag)} N", (vx, vy))
            for name in MOMENT_NAMES:
                mz = float(getattr(w, name)[2])
                arc = self.arcs[f"{base}/{name}"]
                if _hidden(abs(mz), max_m):
                    arc.hide()
                    continue
                arc.draw(scales.drawn_sweep(mz), f"{fbd_label(i, name)} {_fmt(mz)} N·m", phi)
            self.tags[k].place(lc, state.q[k])
            frames.append((origin, phi))
        self._layout_fbd(links, frames, max_f, max_m, (state.q[0], state.q[1]))
        self._draw_legend(self.legend, scales, p)
        self.fbd_html = fbd_panel_html(links, scales)

    def _layout_fbd(
        self,
        links: tuple[LinkWrench, ...],
        frames: list[tuple[Point, float]],
        max_f: float,
        max_m: float,
        q: tuple[float, float] | None = None,
    ) -> None:
        """Move the labels of visible arrows clear of each other and of the arrow heads:
        the centroids' tags first, then forces, then moments."""
        items: list[tuple[_Labelled, Point, float]] = []
        boxes: list[tuple[float, float, str, int]] = []
        for k, tag in enumerate(self.tags):
            origin, phi = frames[k]
            wx, wy, _ = rotate_z(phi, tag.want)
            boxes.append((origin[0] + wx, origin[1] + wy, tag.anchor, len(tag.text)))
            items.append((tag, origin, phi))
        for names in (FORCE_NAMES, MOMENT_NAMES):
            for k, w in enumerate(links):
                origin, phi = frames[k]
                for name in names:
                    path = f"/fbd/link{k + 1}/{name}"
                    node: _Arrow | _Arc = (
                        self.arrows[path] if path in self.arrows else self.arcs[path]
                    )
                    v = getattr(w, name)
                    size = _norm(v) if name in FORCE_NAMES else abs(float(v[2]))
                    if _hidden(size, max_f if name in FORCE_NAMES else max_m):
                        continue
                    wx, wy, _ = rotate_z(phi, node.want)
                    boxes.append((origin[0] + wx, origin[1] + wy, node.anchor, len(node.text)))
                    items.append((node, origin, phi))
        m_css = self._m_per_px()
        m = m_css * self._label_scale() * _LAYOUT_MARGIN
        obstacles = self._obstacles(links, m, self._params, q, skip=("C1", "C2"))
        obstacles += _head_boxes(
            [(node, origin, phi) for node, origin, phi in items if isinstance(node, _Arrow)], m
        )
        shifts = layout_labels(boxes, m, obstacles)
        for (placed, _origin, phi), (dx, dy) in zip(items, shifts, strict=True):
            shift = rotate_z(-phi, (dx, dy, 0.0)) if dx or dy else (0.0, 0.0, 0.0)
            placed.commit(shift, 0.3 * m)
            placed.m_per_px = m_css

    @staticmethod
    def _obstacles(
        links: tuple[LinkWrench, ...],
        m: float,
        p: ArmParams | None = None,
        q: tuple[float, float] | None = None,
        skip: tuple[str, ...] = (),
    ) -> list[tuple[float, float, float, float]]:
        """Boxes to keep labels off: joints and centroids, and the arm view's own labels
        (axes, g, C_i, the angles; app.views.scene.arm_label_places says where) but
        those named in ``skip`` (hidden meanwhile).

        ``m`` is metres per pixel for this view's labels; the arm view's are drawn
        at font scale 1.0 against these 0.8, so their boxes are a quarter bigger.
        """
        out = []
        for w in links:
            for pt in (w.p_joint, w.p_com):
                x, y = float(pt[0]), float(pt[1])
                out.append((x - 6 * m, y - 6 * m, x + 6 * m, y + 6 * m))
        if p is not None and q is not None:
            big = m / _LABEL_FONT_SCALE
            for x, y, anchor, text in arm_label_places(p, q):
                if text not in skip:
                    out.append(label_box(x, y, anchor, len(text), big))
        return out

    def _tag_font(self) -> float:
        props = node_props(self.tags[0].label)
        value = getattr(props, "font_screen_scale", _LABEL_FONT_SCALE)
        return float(value) if isinstance(value, (int, float)) else _LABEL_FONT_SCALE

    def _label_scale(self) -> float:
        """How much bigger than created this view's labels are drawn now (projector mode)."""
        for arrow in self.arrows.values():
            scale = node_props(arrow.label)
            value = getattr(scale, "font_screen_scale", None)
            if isinstance(value, (int, float)) and value > 0:
                return float(value) / _LABEL_FONT_SCALE
            break
        return 1.0

    def _m_per_px(self) -> float:
        """Metres per screen pixel in the arm's plane, from the browser's camera if known."""
        cam = self.camera
        try:
            if cam is not None and cam.update_timestamp != 0.0:
                d = float(np.linalg.norm(np.asarray(cam.position) - np.asarray(cam.look_at)))
                # The camera reports device pixels; labels are sized in CSS pixels.
                h = max(1.0, int(cam.image_height) / (self.px_scale or 1.0))
                return 2.0 * d * math.tan(0.5 * float(cam.fov)) / h
        except (AttributeError, AssertionError, TypeError, ValueError):
            pass
        return _DEFAULT_M_PER_PX

    def _draw_legend(self, arrow: _Arrow, scales: FrameScales, p: ArmParams) -> None:
        reach = p.l1 + p.l2
        tail = (-0.6 * reach, -0.35 * reach, _Z_LIFT)
        bar = _LEGEND_BAR * scales.newton_per_metre
        text = f"scale: {_LEGEND_BAR:g} m = {_fmt(bar)} N"
        arrow.draw(tail, (_LEGEND_BAR, 0.0, 0.0), text, (1.0, 0.0))
        arrow.commit()

    # -------------------------------------------------------------- interpretation

    def _interp_nodes_for(self, preset: str, it: Interpretation) -> dict[str, _Arrow | _Arc]:
        nodes = self._interp_nodes.get(preset)
        if nodes is not None:
            return nodes
        nodes = {}
        arcs_at: dict[Point, int] = {}
        for v in it.vectors:
            path = f"/interp/{preset}/{v.key}"
            colour = _vector_colour(v)
            if v.kind in ("moment", "angular_velocity"):
                # Arcs about the same point get growing radii so they do not overlap.
                k = arcs_at.get(v.point, 0)
                arcs_at[v.point] = k + 1
                radius = (0.09 + 0.04 * k) * self.size
                nodes[v.key] = _Arc(self.scene, path, colour, self.size, radius)
            else:
                position = v.kind == "position"
                nodes[v.key] = _Arrow(
                    self.scene,
                    path,
                    colour,
                    self.size,
                    thin=position,
                    label_at=0.5 if position else 1.0,
                )
        self._interp_nodes[preset] = nodes
        return nodes

    def _update_interp(self, preset: str, state: ArmState, derived: Derived) -> None:
        it = interpret(preset, state.params, state.q, state.qd, state.qdd, terms=derived.terms)
        self.interpretation = it
        nodes = self._interp_nodes_for(preset, it)
        forces = [v.magnitude for v in it.vectors if v.kind == "force"]
        moments = [abs(v.vector[2]) for v in it.vectors if v.kind == "moment"]
        speeds = [v.magnitude for v in it.vectors if v.kind == "velocity"]
        max_f = max(forces, default=0.0)
        max_m = max(moments, default=0.0)
        reach = state.params.l1 + state.params.l2
        scales = frame_scales(max_f, max_m, reach)
        self.interp_scales = scales
        metre_per_mps = 1.0 / nice_ceil(max(speeds, default=0.0) / (0.25 * reach))
        phi1, phi2 = derived.phi
        # Arcs start where no link is: at joint 1 away from the base post and link 1,
        # at joint 2 away from both links.
        start_j1 = _free_angle(-0.5 * math.pi, phi1)
        start_j2 = _free_angle(phi1 + math.pi, phi2)
        drawn: list[_Labelled] = []
        for k, tag in enumerate(self.interp_tags):
            # In the world frame: beside link k+1 at C_k+1, as in the free-body view.
            phi = derived.phi[k]
            side = C_LABEL_SIDE_M if state.q[k] >= 0.0 else -C_LABEL_SIDE_M
            c = derived.links[k].p_com
            tag.want = (
                float(c[0]) - side * math.sin(phi),
                float(c[1]) + side * math.cos(phi),
                _Z_LIFT,
            )
            tag.show()
            drawn.append(tag)
        arcs_at: dict[Point, int] = {}
        for v in it.vectors:
            node = nodes[v.key]
            if isinstance(node, _Arc):
                at_base = abs(v.point[0]) + abs(v.point[1]) < 1e-12
                start = start_j1 if at_base else start_j2
                k = arcs_at.get(v.point, 0)  # the k-th arc about a point: its label further round
                arcs_at[v.point] = k + 1
                node.place((v.point[0], v.point[1], _Z_LIFT), start + 0.3 * math.pi * k)
                ok = self._draw_interp_arc(node, v, scales, max_m)
            else:
                ok = self._draw_interp_arrow(node, v, scales, metre_per_mps, max_f)
            if ok:
                drawn.append(node)
        boxes = [(n.want[0], n.want[1], n.anchor, len(n.text)) for n in drawn]
        m_css = self._m_per_px()
        m = m_css * self._label_scale() * _LAYOUT_MARGIN
        obstacles = self._obstacles(
            derived.links, m, state.params, (state.q[0], state.q[1]), skip=("C1", "C2")
        )
        obstacles += _head_boxes(
            [(n, (0.0, 0.0, 0.0), 0.0) for n in drawn if isinstance(n, _Arrow)], m
        )
        shifts = layout_labels(boxes, m, obstacles)
        for placed, (dx, dy) in zip(drawn, shifts, strict=True):
            placed.commit((dx, dy, 0.0), 0.3 * m)
            placed.m_per_px = m_css
        self._draw_legend(self.interp_legend, scales, state.params)
        self.interp_html = interp_panel_html(it, scales)

    @staticmethod
    def _draw_interp_arc(node: _Arc, v: InterpVector, scales: FrameScales, max_m: float) -> bool:
        mz = v.vector[2]
        biggest = max_m if v.kind == "moment" else abs(mz)
        if _hidden(abs(mz), biggest):
            node.hide()
            return False
        if v.kind == "moment":
            sweep = scales.drawn_sweep(mz)
        else:  # an angular velocity: a quarter turn that shows the sense only
            sweep = math.copysign(0.5 * math.pi, mz)
        node.draw(sweep, f"{v.label} {_fmt(mz)} {_unit(v.unit)}", 0.0)
        return True

    @staticmethod
    def _draw_interp_arrow(
        node: _Arrow, v: InterpVector, scales: FrameScales, metre_per_mps: float, max_f: float
    ) -> bool:
        if v.kind == "force":
            factor, biggest = 1.0 / scales.newton_per_metre, max_f
        elif v.kind == "velocity":
            factor, biggest = metre_per_mps, v.magnitude
        else:  # a position vector, drawn true length
            factor, biggest = 1.0, v.magnitude
        if _hidden(v.magnitude, biggest):
            node.hide()
            return False
        tail = (v.point[0], v.point[1], _Z_LIFT)
        delta = (v.vector[0] * factor, v.vector[1] * factor, 0.0)
        text = f"{v.label} {_fmt(v.magnitude)} {_unit(v.unit)}"
        node.draw(tail, delta, text, (v.vector[0], v.vector[1]))
        return True
