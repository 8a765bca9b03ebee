"""Airplanes (nose towards +z, wings along x): straight / swept / delta wings, 0, 2 or 4 engines, tail types."""

from __future__ import annotations

import numpy as np

from .assembly import Assembly
from .params import Params
from .primitives import box, frustum_between, loft

VARIANTS = {
    "wing": ("straight", "swept", "delta"),
    "engines": (0, 2, 4),
    "tail": ("conventional", "t_tail", "twin_fin"),
    "wing_mount": ("low", "mid", "high"),
}

# Chord stations of the airfoil outline, clustered at the leading edge.
_X = (1 - np.cos(np.linspace(0.0, np.pi, 7))) / 2


def _airfoil(chord: float, thickness: float) -> np.ndarray:
    """Closed symmetric NACA-00xx outline (K, 2): (chordwise from the leading edge, thickness offset)."""
    x = _X
    yt = 5 * thickness * (0.2969 * np.sqrt(x) - 0.126 * x - 0.3516 * x ** 2 + 0.2843 * x ** 3 - 0.1015 * x ** 4)
    upper = np.stack([x, yt], axis=1)[1:]
    lower = np.stack([x, -yt], axis=1)[1:][::-1]
    return np.vstack([[[0.0, 0.0]], upper, lower]) * chord


def _surface(root_le, tip_le, root_chord: float, tip_chord: float, thickness: float, vertical: bool = False):
    """Lifting surface lofted between two airfoil sections; chord runs towards -z from each leading edge.

    The thickness offset goes along y (wings) or x (fins, vertical=True).
    """
    rings = []
    for le, c in ((root_le, root_chord), (tip_le, tip_chord)):
        af = _airfoil(c, thickness)
        ring = np.repeat(np.asarray(le, dtype=float)[None], len(af), axis=0)
        ring[:, 2] -= af[:, 0]
        ring[:, 0 if vertical else 1] += af[:, 1]
        rings.append(ring)
    return loft(np.array(rings))


def _fuselage(p: Params, r: float):
    """Loft of circular rings along z in [-0.5, 0.5]; returns (mesh, centreline height y(z))."""
    nose = p.uniform("nose_length", 0.08, 0.18)
    tail = p.uniform("tail_cone_length", 0.2, 0.35)
    upsweep = p.uniform("tail_upsweep", 0.2, 0.8) * r
    k = 12
    t = np.linspace(0.0, 2 * np.pi, k, endpoint=False)

    def centre_y(z: float) -> float:
        s = np.clip((-0.5 + tail - z) / tail, 0.0, 1.0)
        return upsweep * s ** 1.5

    rings = []
    for z in np.concatenate([np.linspace(-0.5, -0.5 + tail, 5), np.linspace(0.5 - nose, 0.5, 6)[:-1]]):
        if z < -0.5 + tail:
            rad = r * (0.2 + 0.8 * ((z + 0.5) / tail) ** 0.7)
        elif z > 0.5 - nose:
            rad = r * np.sqrt(max(1 - ((z - 0.5 + nose) / nose) ** 2, 0.0))
        else:
            rad = r
        rings.append(np.stack([rad * np.cos(t), centre_y(z) + rad * np.sin(t), np.full(k, z)], axis=1))
    mesh = loft(np.array(rings), end_tip=(0.0, 0.0, 0.5))
    return mesh, centre_y


def build(p: Params) -> Assembly:
    wing = p.choice("wing", VARIANTS["wing"])
    engines = p.choice("engines", VARIANTS["engines"])
    tail = p.choice("tail", VARIANTS["tail"])
    mount = p.choice("wing_mount", VARIANTS["wing_mount"])
    r = p.uniform("fuselage_radius", 0.035, 0.07)
    a = Assembly()
    body, centre_y = _fuselage(p, r)
    a.add("fuselage", body)
    # Planform per wing type: (span, root chord, taper, leading-edge sweep in degrees).
    if wing == "straight":
        span, cr, taper, sweep = (p.uniform("span", 0.8, 1.2), p.uniform("root_chord", 0.1, 0.18),
                                  p.uniform("taper", 0.5, 1.0), p.uniform("sweep_deg", 0.0, 8.0))
    elif wing == "swept":
        span, cr, taper, sweep = (p.uniform("span", 0.75, 1.1), p.uniform("root_chord", 0.15, 0.25),
                                  p.uniform("taper", 0.2, 0.45), p.uniform("sweep_deg", 25.0, 40.0))
    else:
        span, cr, taper, sweep = (p.uniform("span", 0.45, 0.75), p.uniform("root_chord", 0.35, 0.55),
                                  p.uniform("taper", 0.03, 0.15), p.uniform("sweep_deg", 45.0, 62.0))
    dihedral = np.radians(p.uniform("dihedral_deg", 0.0, 7.0))
    wz = p.uniform("wing_position", -0.05, 0.12) + cr / 2
    wy = {"low": -0.6 * r, "mid": 0.0, "high": 0.7 * r}[mount]
    tsweep = np.tan(np.radians(sweep))
    ct = cr * taper
    half = span / 2
    for sx in (-1, 1):
        tip = (sx * half, wy + half * np.tan(dihedral), wz - half * tsweep)
        a.add("wings", _surface((0.0, wy, wz), tip, cr, ct, 0.12))

    # Tail surfaces at the end of the fuselage.
    tail_y = centre_y(-0.45)
    fin_h = p.uniform("fin_height", 0.1, 0.2)
    fin_c = p.uniform("fin_chord", 0.1, 0.18)
    fin_sweep = np.tan(np.radians(p.uniform("fin_sweep_deg", 25.0, 50.0)))
    hs_span = span * p.uniform("stabiliser_span_ratio", 0.3, 0.45)
    hs_c = fin_c * 0.85
    fin_le = -0.5 + fin_c + 0.01
    if tail == "twin_fin":
        hs_y = tail_y
        for sx in (-1, 1):
            x = sx * hs_span / 2 * 0.9
            a.add("vertical_tail", _surface((x, hs_y, fin_le), (x, hs_y + fin_h, fin_le - fin_h * fin_sweep),
                                            fin_c, fin_c * 0.6, 0.1, vertical=True))
    else:
        a.add("vertical_tail", _surface((0.0, tail_y, fin_le), (0.0, tail_y + fin_h, fin_le - fin_h * fin_sweep),
                                        fin_c, fin_c * 0.6, 0.1, vertical=True))
        hs_y = tail_y + (fin_h * 0.95 if tail == "t_tail" else 0.0)
    hs_le = fin_le - (fin_h * 0.95 * fin_sweep if tail == "t_tail" else 0.0)
    for sx in (-1, 1):
        a.add("horizontal_tail", _surface((0.0, hs_y, hs_le), (sx * hs_span / 2, hs_y, hs_le - hs_span / 2 * 0.6),
                                          hs_c, hs_c * 0.5, 0.1))
    if engines:
        er = p.uniform("engine_radius", 0.02, 0.04)
        el = p.uniform("engine_length", 0.1, 0.18)
        rear = engines == 2 and tail == "t_tail" and p.flag("rear_engines", 0.6)
        if rear:
            for sx in (-1, 1):
                c = np.array([sx * (r + er * 1.3), centre_y(-0.3) + r * 0.4, -0.3])
                a.add("engines", _nacelle(c, er, el))
                a.add("pylons", box((er * 1.3, er * 0.5, el * 0.5), c - np.array([sx * er * 0.8, 0, 0])))
        else:
            stations = (0.33,) if engines == 2 else (0.28, 0.55)
            for sx in (-1, 1):
                for f in stations:
                    x = sx * half * f
                    le_z = wz - half * f * tsweep
                    wing_y = wy + half * f * np.tan(dihedral)
                    c = np.array([x, wing_y - er * 1.6, le_z + el * 0.35])
                    a.add("engines", _nacelle(c, er, el))
                    a.add("pylons", box((0.006, er * 1.4, el * 0.6), (x, wing_y - er * 0.8, le_z)))
    return a


def _nacelle(centre: np.ndarray, er: float, el: float):
    """Engine pod along z centred at centre (3,): intake radius er, slightly narrower at the exhaust."""
    front, back = centre + np.array([0, 0, el / 2]), centre - np.array([0, 0, el / 2])
    return frustum_between(back, front, er * 0.7, er, 14)

