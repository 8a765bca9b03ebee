"""Cars (front towards +z): sedan / hatchback / pickup / van side profiles extruded across, cylinder wheels."""

from __future__ import annotations

from .assembly import Assembly
from .params import Params
from .primitives import box, cylinder_between, extrude_profile

VARIANTS = {
    "body": ("sedan", "hatchback", "pickup", "van"),
    "hubcaps": (False, True),
    "mirrors": (False, True),
}

_DIMS = {  # length, width, roof height, belt-line height ranges (metres)
    "sedan": ((4.2, 5.1), (1.7, 1.9), (1.35, 1.5), (0.85, 1.0)),
    "hatchback": ((3.7, 4.4), (1.65, 1.85), (1.4, 1.6), (0.85, 1.0)),
    "pickup": ((4.9, 5.8), (1.8, 2.05), (1.75, 1.95), (1.05, 1.2)),
    "van": ((4.5, 5.6), (1.8, 2.05), (1.9, 2.4), (0.95, 1.15)),
}


def build(p: Params) -> Assembly:
    kind = p.choice("body", VARIANTS["body"])
    hubcaps = p.choice("hubcaps", VARIANTS["hubcaps"])
    mirrors = p.choice("mirrors", VARIANTS["mirrors"])
    (l0, l1), (w0, w1), (h0, h1), (b0, b1) = _DIMS[kind]
    length, width = p.uniform("length", l0, l1), p.uniform("width", w0, w1)
    roof, belt = p.uniform("roof_height", h0, h1), p.uniform("belt_height", b0, b1)
    rw = p.uniform("wheel_radius", 0.3, 0.36) if kind in ("sedan", "hatchback") else p.uniform("wheel_radius", 0.34, 0.42)
    clearance = p.uniform("ground_clearance", 0.12, 0.18) if kind != "pickup" else p.uniform("ground_clearance", 0.2, 0.3)
    wheelbase = length * p.uniform("wheelbase_ratio", 0.56, 0.64)
    hz = length / 2
    # Hood length and where the glasshouse starts/ends, per body style (fractions of the length).
    if kind == "sedan":
        hood, rear_deck = p.uniform("hood_share", 0.25, 0.32), p.uniform("trunk_share", 0.16, 0.24)
    elif kind == "hatchback":
        hood, rear_deck = p.uniform("hood_share", 0.2, 0.28), p.uniform("rear_overhang_share", 0.03, 0.06)
    elif kind == "van":
        hood, rear_deck = p.uniform("hood_share", 0.08, 0.18), 0.0
    else:
        hood, rear_deck = p.uniform("hood_share", 0.2, 0.26), p.uniform("bed_share", 0.32, 0.42)
    ws_base = hz - hood * length
    hood_front = belt - p.uniform("hood_drop", 0.05, 0.18)
    lower = [(-hz, clearance + 0.1), (-hz + 0.12, clearance), (hz - 0.2, clearance), (hz, clearance + 0.15),
             (hz, hood_front - 0.05), (hz - 0.1, hood_front), (ws_base, belt), (-hz + 0.05, belt), (-hz, belt - 0.1)]
    a = Assembly()
    a.add("body", extrude_profile(lower, width, "zy"))
    # Glasshouse: slightly narrower than the body, from the windshield base back to the rear window.
    ws_rake = {"sedan": 0.75, "hatchback": 0.7, "pickup": 0.45, "van": 0.5}[kind] * p.uniform("windshield_rake", 0.8, 1.2)
    roof_front = ws_base - ws_rake * (roof - belt)
    if kind == "sedan":
        rw_base = -hz + rear_deck * length
        roof_rear = rw_base + p.uniform("rear_window_rake", 0.7, 1.1) * (roof - belt)
    elif kind == "hatchback":
        rw_base = -hz + rear_deck * length
        roof_rear = rw_base + p.uniform("rear_window_rake", 0.1, 0.4) * (roof - belt)
    elif kind == "van":
        rw_base = -hz + 0.02
        roof_rear = rw_base + 0.05
    else:
        rw_base = -hz + rear_deck * length
        roof_rear = rw_base + 0.05
    greenhouse = [(ws_base, belt - 0.02), (roof_front, roof), (roof_rear, roof), (rw_base, belt - 0.02)]
    a.add("cabin", extrude_profile(greenhouse, width * p.uniform("cabin_width_ratio", 0.82, 0.92), "zy"))
    if kind == "pickup":
        wall_h = p.uniform("bed_wall_height", 0.25, 0.4)
        bed_len = rw_base - 0.04 - (-hz)
        zc = -hz + bed_len / 2
        a.add("bed", box((0.05, wall_h, bed_len), (-width / 2 + 0.025, belt + wall_h / 2, zc)),
              box((0.05, wall_h, bed_len), (width / 2 - 0.025, belt + wall_h / 2, zc)),
              box((width, wall_h, 0.05), (0, belt + wall_h / 2, -hz + 0.025)),
              box((width, wall_h, 0.05), (0, belt + wall_h / 2, rw_base - 0.065)))
    if kind in ("sedan", "hatchback") and p.flag("spoiler", 0.3):
        z = -hz + 0.1 if kind == "sedan" else roof_rear + 0.05
        y = belt + 0.08 if kind == "sedan" else roof + 0.03
        a.add("spoiler", box((width * 0.8, 0.03, 0.2), (0, y, z)))
    tw = p.uniform("tyre_width", 0.18, 0.28)
    front_axle = wheelbase / 2 + p.uniform("axle_shift", -0.1, 0.15)
    for z in (front_axle, front_axle - wheelbase):
        for sx in (-1, 1):
            x_out, x_in = sx * (width / 2 + 0.01), sx * (width / 2 + 0.01 - tw)
            a.add("wheels", cylinder_between((x_in, rw, z), (x_out, rw, z), rw, 20))
            if hubcaps:
                a.add("hubcaps", cylinder_between((x_out - sx * 0.01, rw, z), (x_out + sx * 0.02, rw, z), rw * 0.6, 16))
    if mirrors:
        for sx in (-1, 1):
            a.add("mirrors", box((0.18, 0.12, 0.08), (sx * (width / 2 + 0.06), belt + 0.12, ws_base - 0.1)))
    return a
