"""evaluate(): per-view numbers against a forward pass and metrics computed here directly, the
aggregation against numpy, rows per checkpoint, determinism, --limit, and input errors."""

import numpy as np
import pytest
import torch

from pc_from_image.data.dataset import SynthDataset
from pc_from_image.evaluation.evaluate import evaluate
from pc_from_image.metrics.emd import emd_exact
from pc_from_image.metrics.normalize import normalize_pair
from pc_from_image.metrics.report import compare_clouds, resample
from pc_from_image.training.checkpoint import CheckpointError, load_model

BATCH = 4  # the `evaluated` fixture's batch size: the direct forward uses the same batches


def _direct(path, data_root, n_gt):
    """Forward every test view with the model and inputs built here (not through evaluation/training code)."""
    model, ckpt = load_model(path, "cpu")
    ds = SynthDataset(data_root, "test", n_points=n_gt)
    mean = torch.tensor(model.config.depth.mean).reshape(3, 1, 1)
    std = torch.tensor(model.config.depth.std).reshape(3, 1, 1)
    items = [ds[i] for i in range(len(ds))]
    outs = []
    with torch.inference_mode():
        for start in range(0, len(items), BATCH):
            chunk = items[start : start + BATCH]
            image = torch.stack([(it["image"] - mean) / std for it in chunk])
            mask = torch.stack([it["mask"] for it in chunk])
            K = torch.stack([it["K"] for it in chunk])
            out = model(image, mask) if ckpt["model_kind"] == "psgn" else model(image, mask, K)
            for j in range(len(chunk)):
                outs.append({k: v[j] for k, v in out.items() if k in ("points", "depth_rel", "center")})
    return items, outs


@pytest.mark.parametrize("stage", ["joint", "psgn"])
def test_per_view_numbers_equal_direct_computation(evaluated, weights, eval_data, fast_options, stage):
    method = next(m for m in evaluated.methods if m.stage == stage)
    items, outs = _direct(weights[stage], eval_data, fast_options["gt_points"])
    assert [r["index"] for r in method.samples] == list(range(len(items)))
    for rec, item, out in zip(method.samples, items, outs):
        pred = out["points"].double().numpy()
        gt = item["points"].double().numpy()
        want = compare_clouds(pred, gt, protocol="object", fscore_tau=0.01, n_emd=fast_options["emd_points"], seed=0)
        assert rec["chamfer_l2"] == pytest.approx(want["chamfer_l2"], rel=1e-9)
        assert rec["chamfer_l1"] == pytest.approx(want["chamfer_l1"], rel=1e-9)
        assert rec["emd"] == pytest.approx(want["emd"], rel=1e-9)
        assert rec["iou"] == pytest.approx(want["iou_32"], abs=1e-12)
        assert rec["fscore"] == pytest.approx(want["fscore@0.01"], abs=1e-12)
        assert rec["chamfer_l2"] > 0.01  # a random network: the numbers are far from zero
        if stage == "psgn":
            assert rec["depth_mae"] is None and rec["depth_rel_mae"] is None
        else:
            mask = item["mask"][0]
            pred_z = out["depth_rel"][0].double() + float(out["center"][2])
            err = (pred_z - item["depth"][0].double()).abs()[mask]
            assert rec["depth_mae"] == pytest.approx(float(err.mean()), rel=1e-6)
        assert rec["category"] == item["object_id"].split("-")[0]
        assert rec["name"] == f"{item['object_id']}/view{int(item['view']):02d}"


def test_emd_is_exact_on_seeded_resamples(evaluated, weights, eval_data, fast_options):
    """EMD of a view = emd_exact of the normalised clouds, each resampled to emd_points (seeds 0, 1)."""
    items, outs = _direct(weights["joint"], eval_data, fast_options["gt_points"])
    rec = next(m for m in evaluated.methods if m.stage == "joint").samples[1]
    p, g = normalize_pair(outs[1]["points"].double().numpy(), items[1]["points"].double().numpy(), "object")
    assert p.shape[0] == 64 and g.shape[0] == 2048  # the tiny network's N, the GT points asked for
    n = fast_options["emd_points"]
    assert rec["emd"] == pytest.approx(emd_exact(resample(p, n, 0), resample(g, n, 1)), rel=1e-12)


def test_aggregation_matches_numpy(evaluated):
    for m in evaluated.methods:
        s = m.summary
        assert s["categories"] == ["chair", "table"] and s["counts"] == {"chair": 3, "table": 3}
        for key in m.measured:
            per_cat = {c: np.mean([r[key] for r in m.samples if r["category"] == c]) for c in ("chair", "table")}
            for c in per_cat:
                assert s["per_category"][key][c] == pytest.approx(per_cat[c], rel=1e-12)
            assert s["category_mean"][key] == pytest.approx(np.mean(list(per_cat.values())), rel=1e-12)
            assert s["sample_mean"][key] == pytest.approx(np.mean([r[key] for r in m.samples]), rel=1e-12)


def test_one_row_per_checkpoint_with_what_each_kind_measures(evaluated, weights):
    rows = {m.stage: m for m in evaluated.methods}
    assert [m.stage for m in evaluated.methods] == ["joint", "pcn", "psgn", "depth"]
    assert len({m.name for m in evaluated.methods}) == 4
    assert rows["joint"].name == "joint (joint/best.pt)" and rows["joint"].weights == str(weights["joint"])
    assert rows["pcn"].completion_kind == "pcn" and rows["joint"].completion_kind == "grid"
    assert rows["psgn"].kind == "psgn" and rows["psgn"].completion_kind is None
    assert all(r["depth_mae"] is None for r in rows["psgn"].samples)
    assert all(r["chamfer_l2"] is None and r["depth_mae"] is not None for r in rows["depth"].samples)
    assert all(r["emd"] is not None and r["depth_rel_mae"] is not None for r in rows["pcn"].samples)
    assert all(m.step == 7 and len(m.sha256) == 64 for m in evaluated.methods)


def test_header_names_protocol_data_and_code(evaluated):
    h = evaluated.header
    assert h["protocol"] == "object" and h["split"] == "test" and h["samples"] == 6
    assert h["samples_per_category"] == {"chair": 3, "table": 3}
    assert h["data"]["manifest_seed"] == 0 and h["data"]["objects"] == 2 and h["data"]["views"] == 6
    assert h["package_version"] and h["device"] == "cpu"
    assert h["commit"] is None or len(h["commit"]["hash"]) == 40


def test_deterministic_and_independent_of_the_other_rows(evaluated, weights, eval_data, fast_options):
    again = evaluate([weights["psgn"], weights["joint"]], str(eval_data), batch_size=BATCH, device="cpu", seed=0, **fast_options)
    assert [m.stage for m in again.methods] == ["psgn", "joint"]  # rows in the order given
    first = {m.stage: m for m in evaluated.methods}
    for m in again.methods:
        assert m.samples == first[m.stage].samples  # bit for bit
        assert m.summary == first[m.stage].summary


def test_limit_takes_evenly_spaced_views(evaluated, weights, eval_data, fast_options):
    res = evaluate([weights["joint"], weights["joint"]], str(eval_data), limit=2, batch_size=BATCH, device="cpu", **fast_options)
    assert res.header["samples"] == 2 and "2 evenly spaced views" in res.header["selection"]
    full = next(m for m in evaluated.methods if m.stage == "joint").samples
    a, b = res.methods
    assert [r["name"] for r in a.samples] == ["chair-00000/view00", "table-00000/view02"]  # first and last view
    # Other batches give the convolutions other shapes, which moves float results in the last digits.
    for got, want in zip(a.samples, [full[0], full[5]]):
        assert got.keys() == want.keys()
        for key, value in want.items():
            if isinstance(value, float):
                assert got[key] == pytest.approx(value, rel=1e-6, abs=1e-9), key
            else:
                assert got[key] == value, key
    assert b.name == a.name + " #2"  # the same file twice: two rows, told apart


def test_bad_weights_name_the_file(tmp_path, weights, eval_data):
    missing = tmp_path / "nope.pt"
    with pytest.raises(CheckpointError, match=str(missing)):
        evaluate([weights["joint"], missing], str(eval_data), device="cpu")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="junk.pt: not a readable checkpoint"):
        evaluate([junk], str(eval_data), device="cpu")


def test_bad_data_and_options(tmp_path, weights, eval_data):
    with pytest.raises(FileNotFoundError, match="no such data set folder"):
        evaluate([weights["joint"]], str(tmp_path / "none"), device="cpu")
    with pytest.raises(FileNotFoundError, match="manifest"):
        evaluate([weights["joint"]], str(tmp_path), device="cpu")
    with pytest.raises(ValueError, match="holds no views"):
        evaluate([weights["joint"]], str(eval_data), split="train", device="cpu")
    with pytest.raises(ValueError, match="split must be one of"):
        evaluate([weights["joint"]], str(eval_data), split="dev", device="cpu")
    with pytest.raises(FileNotFoundError, match="Pix3D folder"):
        evaluate([weights["joint"]], f"pix3d:{tmp_path / 'none'}", device="cpu")
    with pytest.raises(ValueError, match="protocol must be one of"):
        evaluate([weights["joint"]], str(eval_data), protocol="unit", device="cpu")
    with pytest.raises(ValueError, match="limit must be"):
        evaluate([weights["joint"]], str(eval_data), limit=-1, device="cpu")
    with pytest.raises(ValueError, match="at least one checkpoint"):
        evaluate([], str(eval_data), device="cpu")


def test_pix3d_data_under_the_pix3d_protocol(tmp_path, weights, fast_options):
    from evaluation_helpers import make_eval_pix3d
    from pc_from_image.data.adapters.pix3d import Pix3DConfig, Pix3DDataset
    from pc_from_image.data.adapters.view_crop import CropConfig

    root = make_eval_pix3d(tmp_path / "pix3d", records=3)
    res = evaluate([weights["joint"]], f"pix3d:{root}", protocol="pix3d", pix3d_train_count=1, device="cpu", **fast_options)
    assert res.header["data"]["kind"] == "pix3d" and res.header["protocol"] == "pix3d"
    assert res.categories == ["chair"] and res.header["samples"] == 2  # records 1 and 2 are the test split
    m = res.methods[0]
    assert [r["name"] for r in m.samples] == ["img/chair/0001.png", "img/chair/0002.png"]
    ds = Pix3DDataset(root, "test", "chair", Pix3DConfig(train_count=1, crop=CropConfig(size=32), n_points=fast_options["gt_points"]))
    model, _ = load_model(weights["joint"], "cpu")
    mean = torch.tensor(model.config.depth.mean).reshape(3, 1, 1)
    std = torch.tensor(model.config.depth.std).reshape(3, 1, 1)
    for i, rec in enumerate(m.samples):
        item = ds[i]
        with torch.inference_mode():
            out = model(((item["image"] - mean) / std)[None], item["mask"][None], item["K"][None])
        want = compare_clouds(out["points"][0].double().numpy(), item["points"].double().numpy(), protocol="pix3d",
                              n_emd=fast_options["emd_points"], seed=0)
        assert rec["chamfer_l2"] == pytest.approx(want["chamfer_l2"], rel=1e-6)
        assert rec["iou"] == pytest.approx(want["iou_32"], abs=1e-12)
        valid = item["mask"][0] & (item["depth"][0] > 0)
        assert valid.sum() > 20  # the rendered GT depth covers the silhouette
        pred_z = out["depth_rel"][0, 0].double() + float(out["center"][0, 2])
        assert rec["depth_mae"] == pytest.approx(float((pred_z - item["depth"][0].double()).abs()[valid].mean()), rel=1e-5)
    assert m.summary["category_mean"]["chamfer_l2"] == pytest.approx(np.mean([r["chamfer_l2"] for r in m.samples]), rel=1e-12)


def test_progress_bar_reports_each_checkpoint(weights, eval_data, fast_options):
    from rich.console import Console

    console = Console(record=True, width=120, force_terminal=False)
    evaluate([weights["psgn"]], str(eval_data), limit=1, device="cpu", progress=True, console=console, **fast_options)
    text = console.export_text()
    assert "psgn (psgn/best.pt)" in text and "1/1" in text
