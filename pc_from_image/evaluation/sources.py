"""Where the evaluated views come from: a ``--data`` kind whose data.sources entry provides ``ground_truth``.

The value is parsed by data.sources.parse_data_spec (the grammar train and finetune share) with
``eval_data_kinds()``: today DIR / synth:DIR (a rendered data set) and pix3d:ROOT. A source yields
the *raw* view data set (items as data.dataset.SynthDataset documents them: image, mask, depth, K,
center_uvz, points in the view object frame, category, object), plus what the report header needs
and a name for every view (data.sources.ViewSource). The network inputs are made from these items
by training.samples.TrainingSamples, exactly as in training. The openers are the kinds' own
(data/openers.py for the built-in ones). Imports no torch (EvalConfig validates with it).
"""

from __future__ import annotations

from typing import Any

from pc_from_image.data.sources import GROUND_TRUTH, DataSpec, ViewSource, kinds_providing

EVAL_DATA = GROUND_TRUTH  # what evaluation reads from --data: views with 3D ground truth (folder:DIR has none)


def eval_data_kinds() -> tuple[str, ...]:
    """The --data kinds `pcfi evaluate` takes: those whose entry provides ground_truth."""
    return kinds_providing(EVAL_DATA)


def open_source(spec: DataSpec, split: str, input_size: int, options: Any) -> ViewSource:
    """Open ``split`` of the data set with its kind's ground_truth opener. options: the EvalConfig
    (gt_points 0 = every stored GT point, Pix3D: 16384 sampled; categories; pix3d_train_count).
    input_size is the crop side Pix3D photos are cut to (synth views are resized by
    TrainingSamples). Raises FileNotFoundError / ValueError naming the data set on any problem."""
    kinds = eval_data_kinds()
    if spec.kind not in kinds:
        raise ValueError(f"{spec.root}: {spec.kind} data cannot be evaluated (no 3D ground truth); give one of {kinds}")
    return spec.open(EVAL_DATA, split, input_size, options)
