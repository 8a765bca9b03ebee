"""Watercraft (bow towards +z): sailboats, motorboats, canoes and ships on a hull lofted from cross-sections."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, extrude_profile, frustum_between, loft, rotation

VARIANTS = {
    "type": ("sailboat", "motorboat", "canoe", "ship"),
}


def hull(length: float, beam: float, depth: float, fullness: float, transom: float, sheer: float,
         stern_sheer: float = 0.0, keel_rise: float = 0.1, stations: int = 12, k: int = 13):
    """Hull loft: cross-sections (lower half super-ellipses with exponent `fullness`) along z.

    The stern is at z=-length/2 (a flat transom of half-width transom*beam/2 when transom > 0,
    else pointed), the bow a point at z=+length/2. Deck edge at y = sheer(s), keel depth `depth`
    amidships, rising by keel_rise*depth towards the ends.
    """
    s_vals = np.linspace(0.0, 1.0, stations + 1)[:-1]
    if transom <= 0:
        s_vals = s_vals[1:]
    t = np.linspace(-1.0, 1.0, k)

    def deck(s: float) -> float:
        return sheer * s ** 2 + stern_sheer * (1 - s) ** 2

    rings = []
    for s in s_vals:
        fwd = np.clip((s - 0.45) / 0.55, 0.0, 1.0)
        aft = np.clip((0.25 - s) / 0.25, 0.0, 1.0)
        half = beam / 2 * np.sqrt(1 - fwd ** 2) * (1 - (1 - transom) * aft ** 2)
        half = max(half, beam * 0.02)
        keel = depth * (1 - keel_rise * (fwd ** 2 + aft ** 2))
        y_deck = deck(s)
        x = half * t
        y = y_deck - keel * (1 - np.abs(t) ** fullness) ** (1 / fullness)
        z = np.full(k, -length / 2 + s * length)
        rings.append(np.stack([x, y, z], axis=1))
    bow = (0.0, deck(1.0), length / 2)
    stern = None if transom > 0 else (0.0, deck(0.0), -length / 2)
    return loft(np.array(rings), start_tip=stern, end_tip=bow), deck


def build(p: Params) -> Assembly:
    kind = p.choice("type", VARIANTS["type"])
    a = Assembly()
    L = 1.0
    if kind == "sailboat":
        _sailboat(a, p, L)
    elif kind == "motorboat":
        _motorboat(a, p, L)
    elif kind == "canoe":
        _canoe(a, p, L)
    else:
        _ship(a, p, L)
    return a


def _sailboat(a: Assembly, p: Params, L: float) -> None:
    beam = L * p.uniform("beam_ratio", 0.25, 0.35)
    depth = L * p.uniform("depth_ratio", 0.06, 0.1)
    mesh, deck = hull(L, beam, depth, p.uniform("fullness", 1.6, 2.4), p.uniform("transom", 0.3, 0.7),
                      L * p.uniform("sheer", 0.02, 0.05))
    a.add("hull", mesh)
    keel_d = L * p.uniform("keel_depth", 0.12, 0.25)
    kc = L * p.uniform("keel_chord", 0.12, 0.25)
    keel = [(kc / 2, -depth * 0.9), (-kc / 2, -depth * 0.9), (-kc * 0.4, -depth - keel_d), (kc * 0.2, -depth - keel_d)]
    a.add("keel", extrude_profile(keel, 0.015, "zy", (0, 0, 0.0)),
          extrude_profile([(0.03, -depth * 0.5), (-0.03, -depth * 0.5), (-0.03, -depth - 0.08), (0.0, -depth - 0.08)],
                          0.01, "zy", (0, 0, -L * 0.42)))
    mast_z = L * p.uniform("mast_position", 0.05, 0.2)
    mast_h = L * p.uniform("mast_height", 1.0, 1.5)
    base_y = deck(0.5 + mast_z / L)
    a.add("rig", cylinder_between((0, base_y - 0.02, mast_z), (0, base_y + mast_h, mast_z), 0.008, 8))
    boom_y = base_y + 0.08
    boom_len = L * p.uniform("boom_length", 0.35, 0.5)
    a.add("rig", cylinder_between((0, boom_y, mast_z), (0, boom_y, mast_z - boom_len), 0.006, 8))
    rig = p.choice("rig", ("sloop", "cat"))
    a.add("sails", extrude_profile([(mast_z - 0.01, boom_y + 0.01), (mast_z - boom_len, boom_y + 0.01),
                                    (mast_z - 0.01, base_y + mast_h * 0.97)], 0.004, "zy"))
    if rig == "sloop":
        bow_z = L / 2 - 0.03
        a.add("sails", extrude_profile([(mast_z + 0.01, base_y + 0.04), (bow_z, deck(0.97) + 0.02),
                                        (mast_z + 0.01, base_y + mast_h * 0.8)], 0.004, "zy"))
    if p.flag("cabin", 0.6):
        cl = L * 0.25
        a.add("cabin", box((beam * 0.5, depth * 0.8, cl), (0, deck(0.45) + depth * 0.3, -L * 0.02)))


def _motorboat(a: Assembly, p: Params, L: float) -> None:
    beam = L * p.uniform("beam_ratio", 0.3, 0.4)
    depth = L * p.uniform("depth_ratio", 0.08, 0.13)
    mesh, deck = hull(L, beam, depth, p.uniform("fullness", 1.1, 1.6), p.uniform("transom", 0.75, 0.95),
                      L * p.uniform("sheer", 0.03, 0.07), keel_rise=0.3)
    a.add("hull", mesh)
    top = p.choice("superstructure", ("console", "cabin"))
    if top == "console":
        cz = -L * p.uniform("console_position", 0.0, 0.15)
        y = deck(0.5 + cz / L)
        a.add("superstructure", box((beam * 0.35, 0.12 * L, 0.1 * L), (0, y + 0.05 * L, cz)))
        a.add("windshield", box((beam * 0.45, 0.06 * L, 0.01), (0, y + 0.13 * L, cz + 0.05 * L),
                                rot=rotation("x", -0.5)))
    else:
        cl = L * p.uniform("cabin_length", 0.35, 0.5)
        ch = L * p.uniform("cabin_height", 0.08, 0.14)
        z1 = L * 0.15
        y = deck(0.5)
        prof = [(z1, y - 0.01), (z1 - 0.06 * L - ch * 0.6, y + ch), (z1 - cl, y + ch), (z1 - cl, y - 0.01)]
        a.add("superstructure", extrude_profile(prof, beam * 0.7, "zy"))
        if p.flag("flybridge", 0.4):
            a.add("superstructure", box((beam * 0.6, 0.01, cl * 0.6), (0, y + ch + 0.05, z1 - cl * 0.55)),
                  *[cylinder_between((sx * beam * 0.25, y + ch, z1 - cl * 0.4), (sx * beam * 0.25, y + ch + 0.05,
                                                                                  z1 - cl * 0.4), 0.004, 6)
                    for sx in (-1, 1)])
    if p.flag("outboard", 0.6):
        y = deck(0.0)
        n = p.integer("outboards", 1, 2)
        for x in np.linspace(-0.08, 0.08, n) if n > 1 else [0.0]:
            a.add("motor", box((0.05, 0.07, 0.06), (x, y + 0.03, -L / 2 - 0.03)),
                  box((0.02, 0.12, 0.03), (x, y - 0.06, -L / 2 - 0.03)))


def _canoe(a: Assembly, p: Params, L: float) -> None:
    beam = L * p.uniform("beam_ratio", 0.12, 0.18)
    depth = L * p.uniform("depth_ratio", 0.05, 0.08)
    end_rise = L * p.uniform("end_rise", 0.02, 0.06)
    mesh, deck = hull(L, beam, depth, p.uniform("fullness", 1.8, 2.6), 0.0, end_rise, stern_sheer=end_rise,
                      keel_rise=0.4)
    a.add("hull", mesh)
    n = p.integer("thwarts", 2, 3)
    for z in np.linspace(-0.3 * L, 0.3 * L, n):
        a.add("thwarts", box((beam * 0.85, 0.008, 0.03), (0, deck(0.5 + z / L) + 0.004, z)))
    if p.flag("paddle", 0.5):
        a.add("paddle", cylinder_between((beam * 0.1, deck(0.5) + 0.02, -0.2 * L), (beam * 0.1, deck(0.5) + 0.02,
                                                                                      0.15 * L), 0.005, 6),
              box((0.04, 0.005, 0.1 * L), (beam * 0.1, deck(0.5) + 0.02, 0.2 * L)))


def _ship(a: Assembly, p: Params, L: float) -> None:
    beam = L * p.uniform("beam_ratio", 0.12, 0.18)
    depth = L * p.uniform("depth_ratio", 0.07, 0.11)
    mesh, deck = hull(L, beam, depth, p.uniform("fullness", 3.0, 5.0), p.uniform("transom", 0.6, 0.85),
                      L * p.uniform("sheer", 0.01, 0.03), keel_rise=0.15)
    a.add("hull", mesh)
    kind = p.choice("ship_kind", ("cargo", "liner", "warship"))
    y0 = deck(0.3)
    if kind == "cargo":
        bz = -L * 0.36
        bh = L * p.uniform("bridge_height", 0.08, 0.14)
        a.add("superstructure", box((beam * 0.8, bh, L * 0.08), (0, y0 + bh / 2, bz)))
        stacks = p.integer("container_rows", 3, 6)
        ch = L * p.uniform("container_height", 0.03, 0.07)
        z = np.linspace(-L * 0.26, L * 0.3, stacks)
        for zi in z:
            a.add("cargo", box((beam * 0.75, ch, L * 0.07), (0, deck(0.5 + zi / L) + ch / 2, zi)))
        a.add("funnel", cylinder_between((0, y0 + bh - 0.01, bz - 0.02), (0, y0 + bh + 0.05, bz - 0.03), 0.02, 10))
    elif kind == "liner":
        decks = p.integer("decks", 2, 4)
        dl = L * p.uniform("superstructure_length", 0.45, 0.65)
        dh = 0.025
        for i in range(decks):
            ln = dl * (1 - 0.12 * i)
            a.add("superstructure", box((beam * (0.8 - 0.05 * i), dh, ln), (0, y0 + dh * (i + 0.5), -L * 0.05)))
        funnels = p.integer("funnels", 1, 3)
        for zi in np.linspace(-0.1 * L, 0.05 * L, funnels) if funnels > 1 else [-0.05 * L]:
            a.add("funnel", frustum_between((0, y0 + dh * decks - 0.005, zi), (0, y0 + dh * decks + 0.07, zi - 0.015),
                                            0.025, 0.02, 12))
    else:
        a.add("superstructure", box((beam * 0.6, L * 0.06, L * 0.25), (0, y0 + L * 0.03, -L * 0.02)),
              box((beam * 0.4, L * 0.05, L * 0.1), (0, y0 + L * 0.085, 0.0)))
        for zt in (L * 0.25, -L * 0.3):
            yt = deck(0.5 + zt / L)
            a.add("turrets", cylinder_between((0, yt, zt), (0, yt + 0.025, zt), beam * 0.2, 14),
                  cylinder_between((0, yt + 0.012, zt), (0, yt + 0.012, zt + np.sign(zt) * L * 0.1), 0.005, 6))
        a.add("funnel", cylinder_between((0, y0 + L * 0.05, -L * 0.1), (0, y0 + L * 0.1, -L * 0.1), 0.018, 10))
    a.add("mast", cylinder_between((0, y0, L * 0.05), (0, y0 + L * p.uniform("mast_height", 0.12, 0.25), L * 0.05),
                                   0.005, 6))
