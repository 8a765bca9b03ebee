"""Rifles (muzzle towards +z): fixed / skeleton / folding / no stock, optional scope, box / curved / tube magazines."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, box_between, cylinder_between, extrude_profile, frustum_between, loft

VARIANTS = {
    "stock": ("fixed", "skeleton", "folding", "none"),
    "scope": (False, True),
    "magazine": ("box", "curved", "tube", "none"),
    "handguard": ("none", "round", "square"),
}


def build(p: Params) -> Assembly:
    stock = p.choice("stock", VARIANTS["stock"])
    scope = p.choice("scope", VARIANTS["scope"])
    mag = p.choice("magazine", VARIANTS["magazine"])
    guard = p.choice("handguard", VARIANTS["handguard"])
    lr = p.uniform("receiver_length", 0.2, 0.35)
    rh = p.uniform("receiver_height", 0.045, 0.08)
    rw = p.uniform("receiver_width", 0.028, 0.045)
    lb = p.uniform("barrel_length", 0.35, 0.7)
    br = p.uniform("barrel_radius", 0.008, 0.014)
    a = Assembly()
    a.add("receiver", box((rw, rh, lr), (0, 0, 0)))
    by = rh * 0.2
    z_front = lr / 2
    a.add("barrel", cylinder_between((0, by, z_front - 0.02), (0, by, z_front + lb), br, 14))
    if p.flag("muzzle_device", 0.5):
        a.add("barrel", cylinder_between((0, by, z_front + lb - 0.01), (0, by, z_front + lb + 0.05), br * 1.6, 14))
    if guard != "none":
        gl = lb * p.uniform("handguard_share", 0.3, 0.6)
        gr = p.uniform("handguard_radius", 0.018, 0.03)
        if guard == "round":
            a.add("handguard", cylinder_between((0, by - 0.005, z_front - 0.01), (0, by - 0.005, z_front + gl), gr, 14))
        else:
            a.add("handguard", box((gr * 1.8, gr * 2, gl), (0, by - 0.005, z_front + gl / 2 - 0.01)))
    # Pistol grip behind the trigger, raked back; a trigger guard in front of it.
    gz = -lr / 2 + p.uniform("grip_offset", 0.04, 0.1)
    rake = p.uniform("grip_rake", 0.2, 0.45)
    glen = p.uniform("grip_length", 0.09, 0.13)
    tip = np.array([0, -rh / 2 - glen * np.cos(rake), gz - glen * np.sin(rake)])
    a.add("grip", box_between((0, -rh / 2 + 0.01, gz), tip, rw * 0.9, 0.035))
    a.add("grip", box((0.006, 0.006, 0.06), (0, -rh / 2 - 0.03, gz + 0.045)),
          box((0.006, 0.03, 0.006), (0, -rh / 2 - 0.015, gz + 0.075)))
    _stock(a, p, stock, lr, rh, rw)
    if scope:
        sl = p.uniform("scope_length", 0.2, 0.35)
        sr = p.uniform("scope_radius", 0.012, 0.02)
        sy = rh / 2 + p.uniform("scope_height", 0.025, 0.05)
        z0 = -sl / 2 + 0.02
        a.add("scope", cylinder_between((0, sy, z0), (0, sy, z0 + sl), sr, 14),
              frustum_between((0, sy, z0 + sl), (0, sy, z0 + sl + 0.06), sr, sr * 1.6, 14),
              frustum_between((0, sy, z0), (0, sy, z0 - 0.04), sr, sr * 1.3, 14),
              box((0.015, sy - rh / 2, 0.015), (0, (sy + rh / 2) / 2, z0 + sl * 0.25)),
              box((0.015, sy - rh / 2, 0.015), (0, (sy + rh / 2) / 2, z0 + sl * 0.75)))
    elif p.flag("iron_sights", 0.7):
        a.add("sights", box((0.006, 0.02, 0.01), (0, by + br + 0.01, z_front + lb - 0.03)),
              box((0.012, 0.018, 0.015), (0, rh / 2 + 0.009, -lr / 2 + 0.03)))
    if mag != "none":
        _magazine(a, p, mag, lr, rh, rw, by, br, z_front, lb)
    if p.flag("bipod", 0.2):
        bz = z_front + lb * 0.6
        a.add("bipod", *[cylinder_between((0, by - br, bz), (sx * 0.06, by - 0.2, bz + 0.03), 0.005, 8)
                         for sx in (-1, 1)])
    return a


def _stock(a: Assembly, p: Params, stock: str, lr: float, rh: float, rw: float) -> None:
    if stock == "none":
        a.add("stock", box((rw * 1.05, rh * 1.1, 0.02), (0, 0, -lr / 2 - 0.01)))
        return
    sl = p.uniform("stock_length", 0.22, 0.35)
    butt = p.uniform("butt_height", 0.1, 0.15)
    drop = p.uniform("stock_drop", 0.0, 0.04)
    z0, z1 = -lr / 2 + 0.01, -lr / 2 - sl
    top0, bot0 = rh / 2, -rh / 2
    top1, bot1 = rh / 2 - drop, rh / 2 - drop - butt
    if stock == "fixed":
        prof = [(z0, top0), (z1, top1), (z1, bot1), (z1 + sl * 0.3, bot1 + butt * 0.2), (z0, bot0)]
        a.add("stock", extrude_profile(prof, rw * 0.9, "zy"))
    elif stock == "skeleton":
        r = 0.008
        a.add("stock", cylinder_between((0, top0 - r, z0), (0, top1 - r, z1), r, 8),
              cylinder_between((0, bot0 + r, z0), (0, bot1 + r, z1), r, 8),
              box((rw * 0.8, butt, 0.02), (0, (top1 + bot1) / 2, z1)))
    else:
        r = 0.006
        mid = (top0 + bot0) / 2
        a.add("stock", *[cylinder_between((sx * rw * 0.3, mid, z0), (sx * rw * 0.3, (top1 + bot1) / 2, z1 + 0.01), r, 8)
                         for sx in (-1, 1)], box((rw * 0.9, butt * 0.8, 0.015), (0, (top1 + bot1) / 2, z1)))


def _magazine(a: Assembly, p: Params, mag: str, lr: float, rh: float, rw: float, by: float, br: float,
              z_front: float, lb: float) -> None:
    if mag == "tube":
        a.add("magazine", cylinder_between((0, by - br - 0.012, z_front - 0.02),
                                           (0, by - br - 0.012, z_front + lb * p.uniform("tube_share", 0.5, 0.85)),
                                           0.011, 12))
        return
    ml = p.uniform("magazine_length", 0.08, 0.2)
    mz = lr / 2 - p.uniform("magazine_offset", 0.05, 0.1)
    mw, md = rw * 0.7, 0.035
    if mag == "box":
        tilt = p.uniform("magazine_rake", 0.0, 0.25)
        bottom = np.array([0, -rh / 2 - ml * np.cos(tilt), mz + ml * np.sin(tilt)])
        a.add("magazine", box_between((0, -rh / 2 + 0.01, mz), bottom, mw, md))
    else:
        # Banana magazine: rectangular sections swept along an arc curving forward.
        bend = p.uniform("magazine_curve", 0.5, 1.0)
        rings = []
        for th in np.linspace(0.0, bend, 6):
            radius = ml / bend
            cz = mz + radius * (1 - np.cos(th))
            cy = -rh / 2 + 0.01 - radius * np.sin(th)
            n = np.array([0.0, np.sin(th), np.cos(th)])  # arc normal in the y-z plane
            c = np.array([0.0, cy, cz])
            rings.append([c + sx * mw / 2 * np.array([1.0, 0, 0]) + sz * md / 2 * n
                          for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        a.add("magazine", loft(np.array(rings)))
