"""Cabinets: doors, drawers, drawers over doors, or open shelves; plinth, legs or no base; knob or bar handles."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, frustum_between

VARIANTS = {
    "front": ("doors", "drawers", "mixed", "open"),
    "base": ("plinth", "legs", "none"),
    "handles": ("knob", "bar"),
}

_GAP = 0.004
_FRONT_T = 0.02


def build(p: Params) -> Assembly:
    front = p.choice("front", VARIANTS["front"])
    base = p.choice("base", VARIANTS["base"])
    handles = p.choice("handles", VARIANTS["handles"])
    w = p.uniform("width", 0.6, 1.4)
    h = w * p.uniform("height_ratio", 0.5, 2.0)
    d = p.uniform("depth", 0.35, 0.6)
    top_t = p.uniform("top_thickness", 0.02, 0.05)
    overhang = p.uniform("top_overhang", 0.0, 0.04)
    a = Assembly()
    if base == "plinth":
        bh = p.uniform("base_height", 0.05, 0.12)
        a.add("base", box((w - 0.04, bh, d - 0.04), (0, bh / 2, -0.01)))
    elif base == "legs":
        bh = p.uniform("base_height", 0.08, 0.25)
        lr = p.uniform("leg_radius", 0.012, 0.03)
        a.add("base", *[frustum_between((sx * (w / 2 - 0.05), 0, sz * (d / 2 - 0.05)),
                                        (sx * (w / 2 - 0.05), bh + 0.01, sz * (d / 2 - 0.05)), lr * 0.6, lr, 10)
                        for sx in (-1, 1) for sz in (-1, 1)])
    else:
        bh = 0.0
    body_h = h - bh - top_t
    y0 = bh
    a.add("top", box((w + 2 * overhang, top_t, d + overhang), (0, h - top_t / 2, overhang / 2)))
    if front == "open":
        _open_shelves(a, p, w, d, y0, body_h)
        return a
    a.add("body", box((w, body_h, d), (0, y0 + body_h / 2, 0)))
    zf = d / 2 + _FRONT_T / 2
    if front == "doors":
        n_doors = p.integer("doors", 1, 3 if w > 0.9 else 2)
        _doors(a, handles, n_doors, w, y0, body_h, zf)
    elif front == "drawers":
        n = p.integer("drawers", 2, 6)
        columns = p.integer("drawer_columns", 1, 2 if w > 0.9 else 1)
        _drawers(a, handles, n, columns, w, y0, body_h, zf)
    else:
        n = p.integer("drawers", 1, 2)
        share = p.uniform("drawer_share", 0.2, 0.4)
        dh = body_h * share
        _drawers(a, handles, n, 1, w, y0 + body_h - dh, dh, zf)
        _doors(a, handles, 2 if w > 0.7 else 1, w, y0, body_h - dh, zf)
    return a


def _handle(a: Assembly, kind: str, x: float, y: float, z: float, vertical: bool) -> None:
    z0 = z + _FRONT_T / 2
    if kind == "knob":
        a.add("handles", cylinder_between((x, y, z0 - 0.002), (x, y, z0 + 0.025), 0.012, 10))
    else:
        half = 0.06
        a0, a1 = ((x, y - half), (x, y + half)) if vertical else ((x - half, y), (x + half, y))
        a.add("handles", cylinder_between((a0[0], a0[1], z0 + 0.025), (a1[0], a1[1], z0 + 0.025), 0.007, 8),
              cylinder_between((a0[0], a0[1], z0 - 0.002), (a0[0], a0[1], z0 + 0.025), 0.005, 6),
              cylinder_between((a1[0], a1[1], z0 - 0.002), (a1[0], a1[1], z0 + 0.025), 0.005, 6))


def _doors(a: Assembly, handles: str, n: int, w: float, y0: float, hgt: float, zf: float) -> None:
    dw = (w - (n + 1) * _GAP) / n
    for i in range(n):
        x = -w / 2 + _GAP + dw / 2 + i * (dw + _GAP)
        a.add("fronts", box((dw, hgt - 2 * _GAP, _FRONT_T), (x, y0 + hgt / 2, zf)))
        # Handles sit on the edge a door swings from: the inner edge of a pair, the right edge alone.
        edge = 1 if (n == 1 or i == 0 or (n == 3 and i == 1)) else -1
        _handle(a, handles, x + edge * (dw / 2 - 0.04), y0 + hgt * 0.5, zf, vertical=True)


def _drawers(a: Assembly, handles: str, n: int, cols: int, w: float, y0: float, hgt: float, zf: float) -> None:
    dh = (hgt - (n + 1) * _GAP) / n
    dw = (w - (cols + 1) * _GAP) / cols
    for c in range(cols):
        x = -w / 2 + _GAP + dw / 2 + c * (dw + _GAP)
        for i in range(n):
            y = y0 + _GAP + dh / 2 + i * (dh + _GAP)
            a.add("fronts", box((dw, dh, _FRONT_T), (x, y, zf)))
            _handle(a, handles, x, y + dh * 0.15, zf, vertical=False)


def _open_shelves(a: Assembly, p: Params, w: float, d: float, y0: float, hgt: float) -> None:
    pt = p.uniform("panel_thickness", 0.015, 0.03)
    n = p.integer("shelves", 1, 4)
    a.add("body", box((pt, hgt, d), (-w / 2 + pt / 2, y0 + hgt / 2, 0)),
          box((pt, hgt, d), (w / 2 - pt / 2, y0 + hgt / 2, 0)),
          box((w, hgt, pt), (0, y0 + hgt / 2, -d / 2 + pt / 2)),
          box((w, pt, d), (0, y0 + pt / 2, 0)))
    for y in np.linspace(y0, y0 + hgt, n + 2)[1:-1]:
        a.add("shelves", box((w - 2 * pt, pt, d - pt), (0, y, pt / 2)))
