"""Sofas: straight, L-shaped (chaise) or loveseat; box / rolled / slim / no arms; cushions; legs or plinth."""

from __future__ import annotations

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, frustum_between, place, rotation

VARIANTS = {
    "layout": ("straight", "l_shape", "loveseat"),
    "arms": ("box", "rolled", "slim", "none"),
    "feet": ("legs", "plinth"),
}


def build(p: Params) -> Assembly:
    layout = p.choice("layout", VARIANTS["layout"])
    arms = p.choice("arms", VARIANTS["arms"])
    feet = p.choice("feet", VARIANTS["feet"])
    width = p.uniform("width", 1.25, 1.6) if layout == "loveseat" else p.uniform("width", 1.8, 2.6)
    depth = p.uniform("depth", 0.8, 1.0)
    seat_h = p.uniform("seat_height", 0.38, 0.48)
    back_h = p.uniform("back_height", 0.7, 0.95)
    back_t = p.uniform("back_thickness", 0.12, 0.25)
    cush_t = p.uniform("cushion_thickness", 0.08, 0.16)
    foot_h = p.uniform("foot_height", 0.06, 0.16) if feet == "legs" else p.uniform("foot_height", 0.04, 0.09)
    arm_range = {"box": (0.12, 0.25), "rolled": (0.14, 0.24), "slim": (0.04, 0.08)}
    aw = p.uniform("arm_width", *arm_range[arms]) if arms != "none" else 0.0
    arm_h = p.uniform("arm_height", 0.55, 0.72) if arms != "none" else 0.0
    chaise = 0.0
    side = 1
    if layout == "l_shape":
        chaise = p.uniform("chaise_extension", 0.5, 0.8)
        side = p.choice("chaise_side", (-1, 1))
        chaise_w = p.uniform("chaise_width", 0.65, 0.9)
    a = Assembly()
    inner = width / 2 - aw
    frame_top = seat_h - cush_t
    seat_d = depth - back_t
    seat_zc = (depth / 2 + (-depth / 2 + back_t)) / 2
    a.add("base", box((2 * inner, frame_top - foot_h, depth), (0, (frame_top + foot_h) / 2, 0)))
    a.add("back", box((2 * inner, back_h - foot_h, back_t), (0, (back_h + foot_h) / 2, -depth / 2 + back_t / 2)))
    if layout == "l_shape":
        cx = side * (inner - chaise_w / 2)
        a.add("base", box((chaise_w, frame_top - foot_h, chaise), (cx, (frame_top + foot_h) / 2, depth / 2 + chaise / 2)))
    # Seat cushions: n side by side; an L-shape's chaise cushion runs to the chaise front.
    if layout == "loveseat":
        n = p.integer("seat_cushions", 1, 2)
    else:
        n = p.integer("seat_cushions", 2, 4)
    gap = 0.01
    cw = (2 * inner - (n - 1) * gap) / n
    for i in range(n):
        x = -inner + cw / 2 + i * (cw + gap)
        d, zc = seat_d, seat_zc
        if layout == "l_shape" and (side * x > inner - chaise_w):
            d, zc = seat_d + chaise, seat_zc + chaise / 2
        a.add("seat_cushions", box((cw, cush_t, d - gap), (x, frame_top + cush_t / 2, zc)))
    if p.flag("back_cushions", 0.6):
        bc_t = p.uniform("back_cushion_thickness", 0.1, 0.18)
        bc_h = back_h - seat_h - 0.02
        tilt = 0.15
        for i in range(n):
            x = -inner + cw / 2 + i * (cw + gap)
            cushion = box((cw, bc_h, bc_t), (0, bc_h / 2, bc_t / 2))
            a.add("back_cushions", place(cushion, rotation("x", -tilt), (x, seat_h, -depth / 2 + back_t - 0.02)))
    if arms != "none":
        ext = [depth, depth]  # front-back length of the left and right arm
        if layout == "l_shape":
            ext[(side + 1) // 2] = depth + chaise
        for sx, length in zip((-1, 1), ext):
            x = sx * (width / 2 - aw / 2)
            zc = -depth / 2 + length / 2
            if arms == "rolled":
                a.add("arms", box((aw, arm_h - foot_h - aw * 0.4, length), (x, (arm_h - aw * 0.4 + foot_h) / 2, zc)),
                      cylinder_between((x, arm_h - aw * 0.55, -depth / 2), (x, arm_h - aw * 0.55, -depth / 2 + length),
                                       aw * 0.6, 16))
            else:
                a.add("arms", box((aw, arm_h - foot_h, length), (x, (arm_h + foot_h) / 2, zc)))
    if feet == "legs":
        lr = p.uniform("leg_radius", 0.015, 0.035)
        hx, z0, z1 = width / 2 - 0.06, -depth / 2 + 0.06, depth / 2 - 0.06
        spots = [(sx * hx, z) for sx in (-1, 1) for z in (z0, z1)]
        if layout == "l_shape":
            spots.append((side * hx, depth / 2 + chaise - 0.06))
            spots.append((side * (inner - chaise_w + 0.06), depth / 2 + chaise - 0.06))
        a.add("feet", *[frustum_between((x, 0, z), (x, foot_h + 0.01, z), lr * 0.6, lr, 10) for x, z in spots])
    else:
        a.add("feet", box((width - 0.06, foot_h + 0.01, depth - 0.06), (0, (foot_h + 0.01) / 2, 0)))
        if layout == "l_shape":
            a.add("feet", box((chaise_w - 0.06, foot_h + 0.01, chaise), (side * (inner - chaise_w / 2),
                                                                        (foot_h + 0.01) / 2, depth / 2 + chaise / 2 - 0.03)))
    return a
