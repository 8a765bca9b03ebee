"""The one tiny model config the tests train and run (32 px input, 16^3 grid, 64 points)."""

TINY_OVERRIDES = {
    "depth.input_size": 32,
    "depth.width": 0.0625,
    "depth.center_hidden": 8,
    "completion.grid_k": 16,
    "completion.width": 0.0625,
    "completion.num_keypoints": 16,
    "completion.num_points": 64,
    "completion.folding_hidden": [16, 16],
    "pcn.width": 0.0625,
    "pcn.max_input_points": 64,
    "psgn.width": 0.0625,
    "psgn.deconv_grid": 4,
    "psgn.num_points": 64,
}
