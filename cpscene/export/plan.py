"""``plan.svg`` / ``plan.png``: a top-down floor plan of the answer (matplotlib ``Figure`` and canvas,
no pyplot and no backend switch; SVG text stays text).

Left: the rooms (outline, id, labels, area), their doors (the leaf and its swing arc) and windows,
and every chosen object copy as a rectangle of its footprint, filled with its main finish colour
and labelled with a short category name, at its pose from the layout stage (a thick edge marks
the front) or, in a room without a layout (labelled INDICATIVE), at the display packing's
position (:mod:`cpscene.export.layout`). Dashed outline: not floor-standing (wall art,
television); hatched red outline: the display packing found no free spot for it.

Right, per room: the objects with their counts, then two rows of swatches - the target
palette (top, widths proportional to the colour weights) and, under each target colour, the
used finish colour the objective matches it to, with the distance ``d`` of that pair; used
colours that are nobody's nearest follow after a gap. Equal-looking columns mean a match.
"""

from __future__ import annotations

import io
import textwrap
from typing import Any

from cpscene.export.layout import Item, RoomLayout, arrange
from cpscene.export.result_view import ResultView, view
from cpscene.problem import Colour, FinishOption, Problem, RoomProblem
from cpscene.verify import colour_distance

SHORT_NAMES: dict[str, str] = {
    "coffee_table": "coffee tbl",
    "dining_table": "dining tbl",
    "side_table": "side tbl",
    "shelving_unit": "shelves",
    "laundry_hamper": "hamper",
    "house_plant": "plant",
    "floor_lamp": "lamp",
    "television": "TV",
    "tv_stand": "TV stand",
    "wall_art": "art",
}


#: a counter shorter than this (m) is not labelled: the sink at its centre names it.
COUNTER_LABEL_MIN = 1.5


def short_name(category: str) -> str:
    """A short plan label: ``coffee_table`` -> ``coffee tbl``, ``shelving_unit_low`` -> ``shelves low``."""
    if category in SHORT_NAMES:
        return SHORT_NAMES[category]
    for key in sorted(SHORT_NAMES, key=len, reverse=True):
        if category.startswith(key + "_"):
            return SHORT_NAMES[key] + " " + category[len(key) + 1:].replace("_", " ")
    return category.replace("_", " ")


def _ink(rgb: tuple[float, float, float]) -> str:
    r, g, b = rgb
    lum = 0.2126 * r + 0.7152 * g + 0.0722 * b
    return "black" if lum > 0.5 else "white"


def _fmt(x: float | None, spec: str = ".4f") -> str:
    return "n/a" if x is None else format(x, spec)


def _title(problem: Problem, rv: ResultView) -> str:
    gap = "n/a" if rv.gap_rel is None else f"{rv.gap_rel:.2%}"
    feas = "" if rv.evaluation.feasible else f" | {len(rv.evaluation.violations)} VIOLATIONS"
    cert = "" if rv.certified_objective == "G" else f" | J = G - h*H = {_fmt(rv.objective_exact)}"
    return (
        f"{problem.name}: G = {rv.g_exact:.4f}{cert} | certified lower bound on {rv.certified_objective} "
        f"{_fmt(rv.certified_lower_bound)} | gap {gap} | {rv.status} | formulation {problem.formulation.name}{feas}"
    )


def _room_label_point(room: RoomProblem, layout: RoomLayout) -> tuple[float, float]:
    from shapely.geometry import Polygon, box
    from shapely.ops import polylabel, unary_union

    poly = Polygon(room.polygon)
    rects = []
    for it in layout.items:
        ex, ey = it.extent
        rects.append(box(it.x - ex / 2, it.y - ey / 2, it.x + ex / 2, it.y + ey / 2))
    free = poly.difference(unary_union(rects)) if rects else poly
    if free.is_empty:
        free = poly
    if free.geom_type != "Polygon":
        free = max(getattr(free, "geoms", [poly]), key=lambda g: g.area if g.geom_type == "Polygon" else 0)
        if free.geom_type != "Polygon":
            free = poly
    p = polylabel(free, tolerance=0.05)
    return float(p.x), float(p.y)


#: the room label's font size (pt) at most, and the width of one of its characters in font sizes
LABEL_PT = 7.5
CHAR_EM = 0.62


def _room_label(room: RoomProblem, layout: RoomLayout, scale: float) -> tuple[float, float, str, float]:
    """Where the room's label goes, its text and font size: the text wrapped to the room's width
    (its reason, for a room without a layout, shortened), the font made smaller until the widest
    line fits in the room, and the centre moved so the label's box stays inside the room's extent
    (``scale``: inches of the drawing per metre)."""
    xs = [p[0] for p in room.polygon]
    lx, ly = _room_label_point(room, layout)
    width_in = (max(xs) - min(xs)) * scale * 0.92
    labels = " + ".join(room.labels)
    lines = [room.room_id] if labels == room.room_id else [room.room_id, labels]
    lines.append(f"{room.area:.1f} m²")
    if layout.arranged and layout.arrangement != "solved":
        lines.append("SAMPLED layout")
    if not layout.arranged and layout.items:
        why = layout.arrangement
        lines.append("INDICATIVE")
        if why not in ("none", ""):
            chars = max(12, int(width_in * 72 / (CHAR_EM * 6.0)))
            lines += textwrap.wrap(f"({textwrap.shorten(why, 60)})", width=chars, max_lines=3, placeholder="...)")
    widest = max(len(line) for line in lines)
    size = max(4.5, min(LABEL_PT, width_in * 72 / (CHAR_EM * widest)))
    half = widest * CHAR_EM * size / 72 / scale / 2 + 0.05  # metres
    lo, hi = min(xs) + half, max(xs) - half
    lx = min(max(lx, lo), hi) if lo <= hi else (min(xs) + max(xs)) / 2
    return lx, ly, "\n".join(lines), size


def _draw_plan(ax: Any, problem: Problem, layouts: dict[str, RoomLayout], scale: float = 1.0) -> None:
    from matplotlib.patches import Polygon as MplPolygon
    from matplotlib.patches import Rectangle

    for room in problem.rooms:
        ax.add_patch(MplPolygon(room.polygon, closed=True, facecolor="#f5f2ea", edgecolor="#333333",
                                linewidth=2.0, zorder=1))
    _draw_openings(ax, problem)
    for room in problem.rooms:
        for it in layouts[room.room_id].items:
            _draw_item(ax, it, Rectangle)
        lx, ly, text, size = _room_label(room, layouts[room.room_id], scale)
        ax.text(lx, ly, text, ha="center", va="center", fontsize=size, color="#222222", zorder=5,
                bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "#999999",
                      "alpha": 0.85, "linewidth": 0.5})


def _draw_openings(ax: Any, problem: Problem) -> None:
    """Doors: a gap in the wall, the leaf (hinged at the segment's first end) and its swing arc in
    the room it opens into; doorways without a leaf: the gap only. Windows: a light blue band."""
    import math

    from matplotlib.patches import Arc

    from cpscene.layout.spec import inward_normal

    seen: set[str] = set()
    for room in problem.rooms:
        for op in room.openings:
            if op.id in seen:
                continue
            seen.add(op.id)
            (x0, y0), (x1, y1) = op.segment
            if op.kind == "window":
                ax.plot([x0, x1], [y0, y1], color="#7fb8e6", linewidth=4.0, solid_capstyle="butt", zorder=2)
                ax.plot([x0, x1], [y0, y1], color="#1f5f99", linewidth=0.6, zorder=2)
                continue
            ax.plot([x0, x1], [y0, y1], color="#f5f2ea", linewidth=3.2, solid_capstyle="butt", zorder=2)
            swing_room = next((r for r in problem.rooms if r.room_id == op.swing), None)
            if swing_room is None:
                continue
            nx, ny = inward_normal(swing_room.polygon, op.segment)
            w = op.width
            ax.plot([x0, x0 + nx * w], [y0, y0 + ny * w], color="#333333", linewidth=1.0, zorder=2)
            a_leaf = math.degrees(math.atan2(ny, nx))
            a_seg = math.degrees(math.atan2(y1 - y0, x1 - x0))
            lo, hi = sorted((a_leaf, a_seg))
            if hi - lo > 180:
                lo, hi = hi, lo + 360
            ax.add_patch(Arc((x0, y0), 2 * w, 2 * w, theta1=lo, theta2=hi, color="#555555", linewidth=0.6,
                             linestyle=":", zorder=2))


def _draw_item(ax: Any, it: Item, rectangle: Any) -> None:
    ex, ey = it.extent
    rgb = it.main_rgb
    kw: dict[str, Any] = {"facecolor": rgb, "edgecolor": "#222222", "linewidth": 0.8, "zorder": 3}
    if not it.floor:
        kw.update(linestyle="--", zorder=4)
    if not it.fits:
        kw.update(hatch="///", edgecolor="#cc0000", linewidth=1.2, zorder=4)
    if it.fixture == "zone":  # a reserved fixture zone (no asset): outlined and dotted
        kw.update(facecolor="#dbe9f4", hatch="..", edgecolor="#2b6a9e", linestyle="-", linewidth=0.9)
    ax.add_patch(rectangle((it.x - ex / 2, it.y - ey / 2), ex, ey, **kw))
    if it.floor and it.fits and it.rotation in (0, 90, 180, 270) and it.elevation == 0.0:
        from cpscene.layout.rules import direction

        fx, fy = direction(it.rotation, "front")
        cx, cy = it.x + fx * ex / 2, it.y + fy * ey / 2
        hx, hy = (ex / 2 * 0.9, 0.0) if fy else (0.0, ey / 2 * 0.9)
        ax.plot([cx - hx, cx + hx], [cy - hy, cy + hy], color="#111111", linewidth=1.8, zorder=4,
                solid_capstyle="butt")
    label = short_name(it.category) + (" zone" if it.fixture == "zone" else "")
    vertical = ey > ex * 1.3 and ex < 0.6
    if it.fixture and it.category == "counter":  # its sink is labelled at the centre: the counter at an end
        if max(ex, ey) < COUNTER_LABEL_MIN:
            return
        dx, dy = (ex * 0.32, 0.0) if ex >= ey else (0.0, ey * 0.32)
        ax.text(it.x + dx, it.y + dy, label, ha="center", va="center", fontsize=5.5, color=_ink(rgb),
                rotation=90 if vertical else 0, zorder=6, clip_on=True)
        return
    size = max(4.0, min(7.0, 9.0 * min(max(ex, ey) / max(len(label) * 0.12, 0.1), 1.0)))
    if min(ex, ey) < 0.12:  # too thin to write in: write beside
        ax.text(it.x, it.y + ey / 2 + 0.03, label, ha="center", va="bottom", fontsize=4.5,
                color="#222222", zorder=6)
        return
    ax.text(it.x, it.y, label, ha="center", va="center", fontsize=size, color=_ink(rgb),
            rotation=90 if vertical else 0, zorder=6, clip_on=True)


#: above this many rooms the plan is drawn compactly (a building): rooms, objects and swatches
#: as a few matplotlib collections instead of one patch each, no per-object labels (they are
#: unreadable at that scale; scene.json lists every object), one line of swatches per room.
COMPACT_ROOMS = 40


def _draw_plan_compact(ax: Any, problem: Problem, layouts: dict[str, RoomLayout]) -> None:
    from matplotlib.collections import PolyCollection

    ax.add_collection(PolyCollection([r.polygon for r in problem.rooms], closed=True, facecolors="#f5f2ea",
                                     edgecolors="#333333", linewidths=0.8, zorder=1))
    _draw_openings(ax, problem)
    boxes, faces, edges, styles = [], [], [], []
    for room in problem.rooms:
        for it in layouts[room.room_id].items:
            ex, ey = it.extent
            x0, y0 = it.x - ex / 2, it.y - ey / 2
            boxes.append(((x0, y0), (x0 + ex, y0), (x0 + ex, y0 + ey), (x0, y0 + ey)))
            faces.append(it.main_rgb)
            edges.append("#222222" if it.fits else "#cc0000")
            styles.append("solid" if it.floor else "dashed")
    if boxes:
        ax.add_collection(PolyCollection(boxes, closed=True, facecolors=faces, edgecolors=edges, linestyles=styles,
                                         linewidths=0.3, zorder=3))
    for room in problem.rooms:
        xs = [x for x, _ in room.polygon]
        ys = [y for _, y in room.polygon]
        ax.text((min(xs) + max(xs)) / 2, max(ys) - 0.15, room.room_id, ha="center", va="top", fontsize=2.5,
                color="#222222", zorder=5)


def _draw_palettes_compact(ax: Any, problem: Problem, rv: ResultView, layouts: dict[str, RoomLayout]) -> None:
    """One row per room: its id, its target palette (widths by weight) and the used finish
    colours (what the objective matched), as two collections of swatches."""
    from matplotlib.collections import PolyCollection

    n = len(problem.rooms)
    ax.set_xlim(0, 10)
    ax.set_ylim(0, n + 1.5)
    ax.axis("off")
    ax.text(0.0, n + 1.2, "per room: target palette | used finish colours", fontsize=5, va="top", ha="left",
            color="#555555")
    finishes_by_name = {f.name: f for r in problem.rooms for fs in r.finishes.values() for f in fs}
    boxes, faces = [], []
    for i, room in enumerate(problem.rooms):
        y = n - i - 0.1
        ax.text(0.0, y + 0.4, room.room_id, fontsize=3.5, va="center", ha="left")
        total_w = sum(max(t.weight, 0.0) for t in room.target_palette) or 1.0
        x = 3.2
        for t in room.target_palette:
            w = 3.0 * max(t.weight, 0.0) / total_w
            boxes.append(((x, y), (x + w, y), (x + w, y + 0.8), (x, y + 0.8)))
            faces.append(t.rgb)
            x += w
        ev = rv.evaluation.rooms.get(room.room_id)
        used = [finishes_by_name[nm] for nm in (ev.used_finishes if ev else ()) if nm in finishes_by_name]
        for k, u in enumerate(used):
            w = 3.6 / max(len(used), 1)
            x = 6.4 + k * w
            boxes.append(((x, y), (x + w, y), (x + w, y + 0.8), (x, y + 0.8)))
            faces.append(u.colour.rgb)
    if boxes:
        ax.add_collection(PolyCollection(boxes, closed=True, facecolors=faces, edgecolors="white", linewidths=0.2))


def _nearest(room: RoomProblem, used: list[FinishOption], problem: Problem) -> list[tuple[Colour, FinishOption | None, float]]:
    out: list[tuple[Colour, FinishOption | None, float]] = []
    for t in room.target_palette:
        if not used:
            out.append((t, None, float("nan")))
            continue
        d, f = min(((colour_distance(t, u.colour, problem.formulation), u) for u in used), key=lambda p: (p[0], p[1].name))
        out.append((t, f, d))
    return out


def _draw_palettes(ax: Any, problem: Problem, rv: ResultView, layouts: dict[str, RoomLayout]) -> None:
    from matplotlib.patches import Rectangle

    block = 4.2
    n = len(problem.rooms)
    ax.set_xlim(0, 10)
    ax.set_ylim(0, n * block + 0.9)
    ax.axis("off")
    finishes_by_name = {f.name: f for r in problem.rooms for fs in r.finishes.values() for f in fs}
    ax.text(0.0, n * block + 0.85, "per room: target palette; under each target colour the used finish colour "
            "it is matched to (d = distance);\nafter the gap: used colours nobody's nearest",
            fontsize=5.5, va="top", ha="left", color="#555555")
    for i, room in enumerate(problem.rooms):
        top = n * block - i * block - 0.3
        ev = rv.evaluation.rooms.get(room.room_id)
        d_text = f"palette distance D = {ev.palette_distance:.3f}" if ev else ""
        ax.text(0.0, top, f"{room.room_id}", fontsize=9, fontweight="bold", va="top", ha="left")
        ax.text(10.0, top, d_text, fontsize=7, va="top", ha="right", color="#444444")
        counts: dict[str, int] = {}
        for it in layouts[room.room_id].items:
            counts[it.category] = counts.get(it.category, 0) + 1
        objs = ", ".join(f"{short_name(c)} x{k}" if k > 1 else short_name(c) for c, k in sorted(counts.items()))
        lines = textwrap.wrap(objs, width=88, max_lines=2, placeholder=" ...") or ["(no objects)"]
        ax.text(0.0, top - 0.7, "\n".join(lines), fontsize=6.2, va="top", ha="left", color="#222222",
                linespacing=1.1)
        used = [finishes_by_name[nm] for nm in (ev.used_finishes if ev else ()) if nm in finishes_by_name]
        x0, width = 1.6, 8.4
        y_t, y_a, h = top - 2.45, top - 3.55, 0.9
        ax.text(x0 - 0.1, y_t + h / 2, "target", fontsize=7, ha="right", va="center")
        ax.text(x0 - 0.1, y_a + h / 2, "achieved", fontsize=7, ha="right", va="center")
        pairs = _nearest(room, used, problem)
        matched = {f.name for _, f, _ in pairs if f is not None}
        extra = [u for u in used if u.name not in matched]
        total_w = sum(max(t.weight, 0.0) for t in room.target_palette) or 1.0
        main_w = width * (0.78 if extra else 1.0)
        x = x0
        for t, f, d in pairs:
            w = main_w * max(t.weight, 0.0) / total_w if total_w else main_w / max(len(pairs), 1)
            ax.add_patch(Rectangle((x, y_t), w, h, facecolor=t.rgb, edgecolor="white", linewidth=0.8))
            if f is not None:
                ax.add_patch(Rectangle((x, y_a), w, h, facecolor=f.colour.rgb, edgecolor="white", linewidth=0.8))
                if w > 0.5:
                    ax.text(x + w / 2, y_a + h / 2, f"d={d:.2f}", fontsize=5, ha="center", va="center",
                            color=_ink(f.colour.rgb))
            else:
                ax.add_patch(Rectangle((x, y_a), w, h, facecolor="none", edgecolor="#999999", hatch="xx",
                                       linewidth=0.5))
            x += w
        if extra:
            x = x0 + main_w + 0.2
            w = (width - main_w - 0.2) / len(extra)
            for u in extra:
                ax.add_patch(Rectangle((x, y_a), w, h, facecolor=u.colour.rgb, edgecolor="white", linewidth=0.8))
                x += w


def _figure(problem: Problem, result: Any) -> Any:
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    rv = view(problem, result)
    layouts = arrange(problem, rv.scene)
    xs = [x for r in problem.rooms for x, _ in r.polygon]
    ys = [y for r in problem.rooms for _, y in r.polygon]
    minx, maxx, miny, maxy = min(xs), max(xs), min(ys), max(ys)
    w_m, h_m = max(maxx - minx, 1.0), max(maxy - miny, 1.0)
    scale = min(1.0, 9.0 / w_m, 8.0 / h_m)  # inches per metre
    plan_w, plan_h = w_m * scale + 0.6, h_m * scale + 0.6
    compact = len(problem.rooms) > COMPACT_ROOMS
    panel_w = 4.6
    panel_h = (0.09 if compact else 1.05) * len(problem.rooms) + 0.3
    fig_w = plan_w + panel_w + 0.4
    fig_h = max(plan_h, panel_h) + 1.2
    # a bare Figure (no pyplot): no backend is chosen or switched, no global figure registry
    fig = Figure(figsize=(fig_w, fig_h), dpi=100)
    ax = fig.add_axes((0.2 / fig_w, 0.5 / fig_h, plan_w / fig_w, (fig_h - 1.2) / fig_h))
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(minx - 0.3, maxx + 0.3)
    ax.set_ylim(miny - 0.3, maxy + 0.3)
    ax.axis("off")
    if compact:
        _draw_plan_compact(ax, problem, layouts)
    else:
        _draw_plan(ax, problem, layouts, scale)
    axp = fig.add_axes(((plan_w + 0.35) / fig_w, 0.5 / fig_h, panel_w / fig_w, (fig_h - 1.2) / fig_h))
    (_draw_palettes_compact if compact else _draw_palettes)(axp, problem, rv, layouts)
    fig.suptitle(_title(problem, rv), fontsize=9, y=1 - 0.18 / fig_h, va="top")
    arranged = sum(1 for lay in layouts.values() if lay.arranged)
    sampled = sum(1 for lay in layouts.values() if lay.arranged and lay.arrangement != "solved")
    how = "CP-SAT layout" + (f" ({sampled} room(s) SAMPLED: a heuristic's verified layout, random sampling or the "
                              "constructive packing)" if sampled else "")
    if arranged == len(layouts):
        note, ink = f"Object positions: {how} of every room (thick edge = front). Colour = main finish.", "#225522"
    elif arranged:
        note, ink = (f"Object positions: {how} in {arranged} of {len(layouts)} rooms; rooms marked INDICATIVE "
                     "are packed for display only. Colour = main finish."), "#aa3300"
    else:
        note, ink = ("Object positions are an INDICATIVE ARRANGEMENT (packed for display; no layout was computed). "
                     "Colour = main finish."), "#aa3300"
    fig.text(0.5, 1 - 0.5 / fig_h, note, ha="center", va="top", fontsize=7, color=ink)
    handles = [
        Patch(facecolor="#c8a070", edgecolor="#222222", label="object (footprint, main finish colour)"),
        Patch(facecolor="#c8a070", edgecolor="#222222", linestyle="--", label="not floor-standing"),
        Patch(facecolor="white", edgecolor="#cc0000", hatch="///", label="no free spot in the display packing"),
    ]
    fig.legend(handles=handles, loc="lower left", fontsize=6.5, ncol=3, frameon=False,
               bbox_to_anchor=(0.2 / fig_w, 0.0))
    return fig


def _render(problem: Problem, result: Any, formats: tuple[tuple[str, int], ...]) -> list[bytes]:
    """Draw once on a bare :class:`~matplotlib.figure.Figure` and print it with the canvas of
    each ``(format, dpi)`` (``FigureCanvasAgg`` for PNG, ``FigureCanvasSVG`` for SVG): the
    user's backend is untouched."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.backends.backend_svg import FigureCanvasSVG

    out = []
    # deterministic SVG ids; text kept as <text> elements (searchable, selectable), not glyph paths
    with matplotlib.rc_context({"svg.hashsalt": "cpscene", "svg.fonttype": "none", "hatch.linewidth": 0.6}):
        fig = _figure(problem, result)
        for fmt, dpi in formats:
            (FigureCanvasSVG if fmt == "svg" else FigureCanvasAgg)(fig)
            buf = io.BytesIO()
            metadata: dict[str, Any] = {"Date": None} if fmt == "svg" else {}
            fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
            out.append(buf.getvalue())
    return out


def plan_svg(problem: Problem, result: Any) -> bytes:
    """The plan as SVG bytes (deterministic for the same inputs)."""
    return _render(problem, result, (("svg", 100),))[0]


def plan_png(problem: Problem, result: Any, dpi: int = 120) -> bytes:
    """The plan as PNG bytes."""
    return _render(problem, result, (("png", dpi),))[0]


def plan_files(problem: Problem, result: Any, dpi: int = 120) -> dict[str, bytes]:
    """``plan.svg`` and ``plan.png`` from one drawing (what :func:`plan_svg` and
    :func:`plan_png` give one by one)."""
    svg, png = _render(problem, result, (("svg", 100), ("png", dpi)))
    return {"plan.svg": svg, "plan.png": png}


__all__ = ["COMPACT_ROOMS", "plan_files", "plan_png", "plan_svg", "short_name"]
