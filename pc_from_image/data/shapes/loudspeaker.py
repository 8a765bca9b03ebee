"""Loudspeakers: tower, bookshelf, subwoofer or satellite; box, tapered or rounded cabinets; drivers, grille, port."""

from __future__ import annotations

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, extrude_profile, frustum_between, rounded_rectangle, sphere

VARIANTS = {
    "type": ("tower", "bookshelf", "subwoofer", "satellite"),
    "cabinet": ("box", "tapered", "rounded"),
    "grille": (False, True),
    "feet": ("spikes", "pads", "plinth"),
}

_SIZES = {  # (width, height, depth) ranges in metres
    "tower": ((0.17, 0.28), (0.85, 1.2), (0.25, 0.4)),
    "bookshelf": ((0.15, 0.25), (0.25, 0.4), (0.2, 0.3)),
    "subwoofer": ((0.3, 0.45), (0.3, 0.45), (0.3, 0.45)),
    "satellite": ((0.09, 0.13), (0.14, 0.22), (0.09, 0.13)),
}


def build(p: Params) -> Assembly:
    kind = p.choice("type", VARIANTS["type"])
    cab = p.choice("cabinet", VARIANTS["cabinet"])
    grille = p.choice("grille", VARIANTS["grille"])
    feet = p.choice("feet", VARIANTS["feet"])
    (w0, w1), (h0, h1), (d0, d1) = _SIZES[kind]
    w, h, d = p.uniform("width", w0, w1), p.uniform("height", h0, h1), p.uniform("depth", d0, d1)
    a = Assembly()
    fh = {"spikes": 0.03, "pads": 0.01, "plinth": 0.03}[feet]
    if feet == "plinth":
        a.add("feet", box((w * 1.25, fh, d * 1.15), (0, fh / 2, 0)))
    else:
        spots = [(sx * (w / 2 - 0.02), sz * (d / 2 - 0.02)) for sx in (-1, 1) for sz in (-1, 1)]
        if feet == "spikes":
            a.add("feet", *[frustum_between((x, 0, z), (x, fh + 0.005, z), 0.001, 0.012, 8) for x, z in spots])
        else:
            a.add("feet", *[cylinder_between((x, 0, z), (x, fh + 0.005, z), 0.015, 10) for x, z in spots])
    y0 = fh
    if cab == "box":
        a.add("cabinet", box((w, h, d), (0, y0 + h / 2, 0)))
    elif cab == "tapered":
        # Side profile whose top is shallower than its bottom (the back slopes forward).
        top_d = d * p.uniform("top_depth_ratio", 0.55, 0.85)
        prof = [(d / 2, y0), (d / 2, y0 + h), (d / 2 - top_d, y0 + h), (-d / 2, y0)]
        a.add("cabinet", extrude_profile(prof, w, "zy"))
    else:
        r = min(w, d) * p.uniform("corner_ratio", 0.15, 0.45)
        a.add("cabinet", extrude_profile(rounded_rectangle(w, d, r, 4), h, "xz", (0, y0 + h / 2, 0)))
    zf = d / 2
    _drivers(a, p, kind, w, h, y0, zf)
    port = p.choice("port", ("none", "front", "rear")) if kind != "satellite" else "none"
    if port != "none":
        pr = 0.02 if kind != "subwoofer" else 0.04
        yp = y0 + (0.12 * h if kind == "tower" else 0.2 * h)
        z = zf if port == "front" else -d / 2
        s = 1 if port == "front" else -1
        a.add("port", cylinder_between((0, yp, z - s * 0.01), (0, yp, z + s * 0.006), pr + 0.008, 14))
    if grille:
        a.add("grille", box((w * 0.94, h * 0.96, 0.008), (0, y0 + h / 2, zf + 0.02)))
    return a


def _drivers(a: Assembly, p: Params, kind: str, w: float, h: float, y0: float, zf: float) -> None:
    """Woofers (and a tweeter) as rims + domes on the front face, z = zf."""
    if kind == "tower":
        n = p.integer("woofers", 2, 4)
        rw = min(w * p.uniform("woofer_ratio", 0.32, 0.42), 0.1)
    elif kind == "bookshelf":
        n = 1
        rw = w * p.uniform("woofer_ratio", 0.32, 0.42)
    elif kind == "subwoofer":
        n = 1
        rw = min(w, h) * p.uniform("woofer_ratio", 0.33, 0.42)
    else:
        n = 1
        rw = w * p.uniform("woofer_ratio", 0.3, 0.4)
    tweeter = kind != "subwoofer"
    rt = min(0.018, w * 0.12)
    top = y0 + h - (0.06 if kind == "tower" else 0.03)
    ys = []
    cursor = top - (2.5 * rt if tweeter else 0.0)
    if kind == "subwoofer":
        ys = [y0 + h / 2]
    else:
        for _ in range(n):
            cursor -= rw + 0.01
            ys.append(cursor)
            cursor -= rw + 0.01
    for y in ys:
        a.add("drivers", cylinder_between((0, y, zf - 0.005), (0, y, zf + 0.012), rw, 20),
              sphere((0, y, zf + 0.01), rw * 0.3, 1))
    if tweeter:
        yt = top - 1.2 * rt
        a.add("tweeter", cylinder_between((0, yt, zf - 0.005), (0, yt, zf + 0.008), rt * 1.4, 14),
              sphere((0, yt, zf + 0.008), rt * 0.7, 1))
