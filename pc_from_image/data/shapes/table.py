"""Tables: rectangular or round/oval tops on four legs, a pedestal or trestles; optional apron and shelf."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, box_between, cylinder_between, ellipse, extrude_profile, frustum_between

VARIANTS = {
    "top": ("rectangular", "round"),
    "base": ("four_legs", "pedestal", "trestle"),
}


def build(p: Params) -> Assembly:
    top = p.choice("top", VARIANTS["top"])
    base = p.choice("base", VARIANTS["base"])
    h = p.uniform("height", 0.42, 0.80)
    tt = p.uniform("top_thickness", 0.02, 0.06)
    if top == "rectangular":
        hx = p.uniform("length", 0.8, 1.8) / 2
        hz = hx * p.uniform("width_ratio", 0.45, 0.9)
        top_mesh = box((2 * hx, tt, 2 * hz), (0, h - tt / 2, 0))
    else:
        hx = p.uniform("radius", 0.35, 0.7)
        hz = hx * p.uniform("oval_ratio", 0.7, 1.0)
        top_mesh = extrude_profile(ellipse(hx, hz, 32), tt, "xz", (0, h - tt / 2, 0))
    a = Assembly()
    a.add("top", top_mesh)
    under = h - tt
    # Legs sit inside the top: at the corners of a rectangle, or at +-45 deg on an ellipse.
    if top == "rectangular":
        inset = p.uniform("leg_inset", 0.03, 0.12)
        cx, cz = hx - inset, hz - inset
    else:
        cx, cz = hx * 0.62, hz * 0.62
    if base == "four_legs":
        _four_legs(a, p, top, cx, cz, under)
    elif base == "pedestal":
        _pedestal(a, p, hx, hz, under)
    else:
        _trestle(a, p, cx, hz, under)
    return a


def _four_legs(a: Assembly, p: Params, top: str, cx: float, cz: float, under: float) -> None:
    shape = p.choice("leg_shape", ("square", "round", "tapered"))
    lt = p.uniform("leg_thickness", 0.03, 0.07)
    splay = p.uniform("leg_splay", 0.0, 0.05) if shape != "square" else 0.0
    legs = []
    for sx in (-1, 1):
        for sz in (-1, 1):
            head = np.array([sx * cx, under, sz * cz])
            foot = head + np.array([sx * splay, -under, sz * splay])
            if shape == "square":
                legs.append(box((lt, under, lt), (head + foot) / 2))
            elif shape == "round":
                legs.append(cylinder_between(foot, head, lt / 2, 12))
            else:
                legs.append(frustum_between(foot, head, lt * 0.25, lt * 0.55, 12))
    a.add("base", *legs)
    if p.flag("apron", 0.6):
        ah = p.uniform("apron_height", 0.05, 0.12)
        y = under - ah / 2
        a.add("apron", box((2 * cx, ah, 0.02), (0, y, cz)), box((2 * cx, ah, 0.02), (0, y, -cz)),
              box((0.02, ah, 2 * cz), (cx, y, 0)), box((0.02, ah, 2 * cz), (-cx, y, 0)))
    if top == "rectangular" and p.flag("shelf", 0.35):
        y = p.uniform("shelf_height", 0.1, 0.3) * under
        a.add("shelf", box((2 * cx + lt, 0.02, 2 * cz + lt), (0, y, 0)))


def _pedestal(a: Assembly, p: Params, hx: float, hz: float, under: float) -> None:
    foot = p.choice("foot", ("disk", "cross"))
    cr = p.uniform("column_radius", 0.04, 0.1)
    parts = [cylinder_between((0, 0, 0), (0, under, 0), cr, 20)]
    if foot == "disk":
        fr = p.uniform("foot_radius", 0.25, 0.45) * max(hx, hz) / 0.5
        parts.append(frustum_between((0, 0, 0), (0, 0.06, 0), fr, fr * 0.5, 24))
    else:
        reach = 0.7 * min(hx, hz) + 0.1
        n = p.integer("feet", 3, 4)
        for k in range(n):
            ang = 2 * np.pi * k / n + np.pi / 4
            tip = np.array([reach * np.cos(ang), 0.025, reach * np.sin(ang)])
            parts.append(box_between((0, 0.05, 0), tip, 0.05, 0.05))
    a.add("base", *parts)


def _trestle(a: Assembly, p: Params, cx: float, hz: float, under: float) -> None:
    post = p.uniform("post_width", 0.05, 0.12)
    foot_len = 1.7 * hz
    parts = []
    for sx in (-1, 1):
        x = sx * cx
        parts.append(box((post, under, post * 0.7), (x, under / 2, 0)))
        parts.append(box((post, 0.05, foot_len), (x, 0.025, 0)))
        parts.append(box((post, 0.04, foot_len * 0.9), (x, under - 0.02, 0)))
    parts.append(box((2 * cx, 0.05, 0.04), (0, under * p.uniform("stretcher_height", 0.25, 0.6), 0)))
    a.add("base", *parts)
