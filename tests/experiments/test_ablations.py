"""The ablation scripts end to end on a tiny data set and tiny checkpoints (tables, JSON, PNGs)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "evaluation"))
sys.path.insert(0, str(REPO / "experiments"))

from evaluation_helpers import make_eval_checkpoint, make_eval_data  # noqa: E402

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("ablate")
    data = make_eval_data(root / "synth")
    return data, {s: make_eval_checkpoint(root / s / "best.pt", s, seed=i) for i, s in enumerate(("joint", "pcn"))}


def test_methods_writes_one_row_per_checkpoint(tiny, tmp_path):
    import methods

    data, w = tiny
    methods.main(["--name", "enc", "--title", "Encoders", "--method", f"grid={w['joint']}", "--method", f"pcn={w['pcn']}",
                  "--data", str(data), "--limit", "3", "--out", str(tmp_path)])
    report = json.loads((tmp_path / "enc.json").read_text())
    assert [m["label"] for m in report["methods"]] == ["grid", "pcn"]
    assert all(m["means"]["CD x1000"] > 0 for m in report["methods"])
    md = (tmp_path / "enc.md").read_text()
    assert "| grid |" in md and "| pcn |" in md and "command: `python experiments/methods.py" in md
    assert (tmp_path / "enc.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "enc" / "results.md").exists()


def test_robustness_noise_sweep_degrades_with_lower_psnr(tiny, tmp_path):
    import robustness

    data, w = tiny
    robustness.main(["--weights", str(w["joint"]), "--data", str(data), "--limit", "2", "--out", str(tmp_path), "--only", "noise", "--emd-points", "64"])
    report = json.loads((tmp_path / "noise.json").read_text())
    psnrs = [r["setting"]["depth_noise_psnr"] for r in report["rows"]]
    assert psnrs == list(robustness.PSNRS)
    clean = report["clean"]["means"]["depth MAE x10"]
    # Noise at 20 dB must move the measured depth error away from the clean one; 50 dB barely.
    by = {r["setting"]["depth_noise_psnr"]: r["means"]["depth MAE x10"] for r in report["rows"]}
    assert abs(by[20.0] - clean) > abs(by[50.0] - clean)
    assert (tmp_path / "noise.png").exists() and "| 20 dB |" in (tmp_path / "noise.md").read_text()


def test_paired_statistics_match_scipy():
    from scipy import stats

    from paired import paired_stats, sign_test_p

    rng = __import__("numpy").random.default_rng(4)
    a = rng.gamma(2.0, 10.0, 60).tolist()
    b = [x + d for x, d in zip(a, rng.normal(-1.0, 3.0, 60))]
    b[0] = a[0]  # a tie: counted in neither direction
    st = paired_stats(a, b, higher_is_better=False)
    t_ref = stats.ttest_rel(b, a)
    assert st["t"] == pytest.approx(t_ref.statistic, rel=1e-9)
    wins = sum(y < x for x, y in zip(a, b))
    losses = sum(y > x for x, y in zip(a, b))
    assert st["better"] == pytest.approx(wins / 60)
    assert st["p_sign"] == pytest.approx(stats.binomtest(wins, wins + losses, 0.5).pvalue, rel=1e-9)
    assert sign_test_p(5, 5) == 1.0 and sign_test_p(0, 0) == 1.0
    assert paired_stats(a, b, higher_is_better=True)["better"] == pytest.approx(losses / 60)
    with pytest.raises(ValueError, match="equally long"):
        paired_stats([1.0, 2.0], [1.0], False)


def test_per_object_means_average_each_objects_views():
    from paired import per_object

    samples = [{"name": f"{obj}/view{v:02d}", "chamfer_l2": float(10 * i + v)} for i, obj in enumerate(["car-1", "chair-7"]) for v in range(3)]
    samples.append({"name": "car-1/view03", "chamfer_l2": 7.0})  # a late view still joins its object
    objects, means = per_object(samples, "chamfer_l2")
    assert objects == ["car-1", "chair-7"]
    assert means == pytest.approx([(0 + 1 + 2 + 7) / 4, (10 + 11 + 12) / 3])


def test_table_prints_the_runs_own_category_means_scaled(tmp_path):
    import table

    run = tmp_path / "run"
    run.mkdir()
    mean = {"chamfer_l2": 0.0421, "emd": 0.1, "iou": 0.3, "fscore": 0.02, "depth_mae": 0.45}
    (run / "results.json").write_text(json.dumps({"methods": [{"name": "joint (w.pt)", "weights": "w.pt", "category_mean": mean,
                                                                "samples": [{}, {}, {}]}]}))
    row = table.headline(run)
    assert row["views"] == 3 and row["chamfer_l2"] == pytest.approx(42.1) and row["depth_mae"] == pytest.approx(4.5)
    assert "| before | 3 | 42.100 | 100.000 | 0.300 | 0.020 | 4.500 |" in table.markdown({"before": row})


def test_curves_reads_samples_seen_and_flat_plane_matches_a_loop(tmp_path):
    import torch

    from experiments.curves import flat_plane_mae, read_curve
    from pc_from_image.config import get_preset
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.training.samples import TrainingSamples

    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"train": {"batch_size": 4, "val_items": 0}}))
    records = [{"event": "start", "world_size": 2}, {"event": "val", "step": 10, "metrics": {"depth_l1": 0.3}},
               {"event": "train", "step": 11}, {"event": "val", "step": 20, "metrics": {"depth_l1": 0.2}}]
    (run / "log.jsonl").write_text("\n".join(json.dumps(r) for r in records))
    assert read_curve(run, "depth_l1") == [(80, 0.3), (160, 0.2)]
    with pytest.raises(ValueError, match="no val record"):
        read_curve(run, "chamfer")
    data = make_eval_data(tmp_path / "data")
    views = TrainingSamples(SynthDataset(data, "test", preload=False, n_points=1), get_preset("cpu"))
    errs = []
    for i in range(len(views)):
        item = views[i]
        rel = [float(v) for v in item["gt_depth_rel"][item["mask"]]]
        med = float(torch.tensor(rel).median())
        errs += [abs(v - med) for v in rel]
    assert len(errs) > 0 and abs(flat_plane_mae(str(data), 0, "test") - sum(errs) / len(errs)) < 1e-6


def test_depth_error_of_the_flat_plane_has_no_shape_term_left_but_its_own(tmp_path):
    from experiments.depth_error import depth_errors

    data = make_eval_data(tmp_path / "data")
    flat = depth_errors(None, str(data), "test", 0)
    assert flat["mae"] > 0 and flat["mae"] == pytest.approx(flat["shape"])  # its median is the truth's


def test_chamfer_split_directions_match_a_loop_and_sum_to_the_metric():
    import numpy as np
    import torch

    from experiments.chamfer_split import directions, prune
    from pc_from_image.metrics.chamfer import chamfer_distance

    rng = np.random.default_rng(3)
    pred, gt = rng.normal(size=(40, 3)), rng.normal(size=(55, 3))
    d_pred, d_gt = directions(pred, gt)
    loop_pred = [min(float(((p - g) ** 2).sum()) for g in gt) for p in pred]
    loop_gt = [min(float(((g - p) ** 2).sum()) for p in pred) for g in gt]
    assert np.allclose(d_pred, loop_pred) and np.allclose(d_gt, loop_gt)
    cd = float(chamfer_distance(torch.from_numpy(pred)[None], torch.from_numpy(gt)[None], squared=True)[0])
    assert cd == pytest.approx(d_pred.mean() + d_gt.mean())
    # pruning: a far stray is the one replaced, by a copy of a kept point; the size stays
    cloud = np.vstack([rng.normal(scale=0.1, size=(19, 3)), [[9.0, 9.0, 9.0]]])
    out = prune(cloud, 0.05, k=4)
    assert out.shape == cloud.shape and not (out == 9.0).all(axis=1).any()
    assert np.array_equal(out[:19], cloud[:19]) and any(np.array_equal(out[19], c) for c in cloud[:19])


def test_chamfer_split_rows_on_a_tiny_checkpoint(tiny):
    from experiments.chamfer_split import split_rows

    data, w = tiny
    row = split_rows(w["joint"], str(data), "test", 3)
    assert row["views"] == 3 and row["cd"] == pytest.approx(row["accuracy"] + row["completeness"])
    oracle = split_rows(w["joint"], str(data), "test", 3, oracle=True)
    assert oracle["views"] == 3 and oracle["cd"] != row["cd"]


def test_empty_views_lists_the_views_below_the_threshold_like_a_loop(tiny):
    import numpy as np

    from empty_views import small_views
    from pc_from_image.data.dataset import SynthDataset

    data, _ = tiny
    counts = {}
    for split in ("train", "val", "test"):
        ds = SynthDataset(data, split, preload=False)
        for i in range(len(ds)):
            o, v = ds.locate(i)
            counts[(ds.objects[o]["id"], split, v)] = int(ds[i]["mask"].sum())
    threshold = int(np.median(list(counts.values()))) + 1
    want = sorted((k[0], k[1], k[2], n) for k, n in counts.items() if n < threshold)
    got = sorted(small_views(Path(data), threshold))
    assert got == want and 0 < len(got) < len(counts)
    assert small_views(Path(data), 0) == []


def test_empty_views_rerender_gives_the_stored_masks_back_and_redraws_only_small_views(tiny):
    import numpy as np

    from empty_views import rerender, small_views

    data, _ = tiny
    everything = small_views(Path(data), 10**6)
    threshold = int(np.median([v[3] for v in everything])) + 1
    small = small_views(Path(data), threshold)
    objects = rerender(Path(data), small, Path("/nonexistent-library"), threshold)
    assert objects and all(o["same"] for o in objects)
    for o in objects:
        for before, after in zip(o["stored"], o["redrawn"]):
            assert after == before if before >= threshold else after >= before
    assert any(a > b for o in objects for b, a in zip(o["stored"], o["redrawn"]))


def test_depth_error_alignments_are_optimal_against_a_search():
    import numpy as np
    import torch

    from experiments.depth_error import aligned_errors

    rng = np.random.default_rng(5)
    gt = torch.tensor(rng.normal(size=31))
    pred = torch.tensor(0.6 * gt.numpy() + 0.3 + rng.normal(scale=0.2, size=31))
    offset, scale_offset = aligned_errors(pred, gt)
    searched = min(float((gt - pred - c).abs().sum()) for c in np.linspace(-2, 2, 4001))
    assert offset <= searched + 1e-9 and offset == pytest.approx(searched, abs=1e-2)
    a, b = np.polyfit(pred.numpy(), gt.numpy(), 1)
    assert scale_offset == pytest.approx(float(np.abs(a * pred.numpy() + b - gt.numpy()).sum()))
    assert aligned_errors(gt, gt)[0] == pytest.approx(0.0) and aligned_errors(2 * gt - 1, gt)[1] == pytest.approx(0.0, abs=1e-9)


def test_error_budget_alignment_matches_polyfit_and_median_per_view():
    import numpy as np
    import torch

    from experiments.error_budget import align_depth

    g = torch.Generator().manual_seed(3)
    pred, gt = torch.randn(2, 1, 6, 6, generator=g), torch.randn(2, 1, 6, 6, generator=g)
    mask = torch.rand(2, 1, 6, 6, generator=g) > 0.4
    shifted, fitted = align_depth(pred, gt, mask, scale=False), align_depth(pred, gt, mask, scale=True)
    for b in range(2):
        m = mask[b, 0]
        p, t = pred[b, 0][m].double().numpy(), gt[b, 0][m].double().numpy()
        lower_median = np.sort(t - p)[(len(p) - 1) // 2]  # torch.median's convention for an even count
        np.testing.assert_allclose(shifted[b, 0][m].numpy(), p + lower_median, rtol=1e-5, atol=1e-6)
        slope, offset = np.polyfit(p, t, 1)
        np.testing.assert_allclose(fitted[b, 0][m].numpy(), slope * p + offset, rtol=1e-5, atol=1e-5)
        assert not shifted[b, 0][~m].any() and not fitted[b, 0][~m].any()


def test_error_budget_camera_point_is_the_pinhole_inverse():
    import torch

    from experiments.error_budget import camera_point

    K = torch.tensor([[60.0, 55.0, 31.5, 30.0]])
    X = torch.tensor([[0.3, -0.2, 2.9]])
    u = K[0, 0] * X[0, 0] / X[0, 2] + K[0, 2]
    v = K[0, 1] * X[0, 1] / X[0, 2] + K[0, 3]
    torch.testing.assert_close(camera_point(torch.tensor([[u, v, X[0, 2]]]), K), X)


@pytest.mark.parametrize("fit", [None, [0.4, 0.1, 0.6]])
def test_error_budget_rows_are_the_pipeline_and_the_oracle(tiny, tmp_path, fit):
    from experiments.chamfer_split import split_rows
    from experiments.error_budget import budget
    from pc_from_image.training.export import export_checkpoint

    data, w = tiny
    weights = str(w["joint"])
    if fit is not None:  # a calibrated centre depth must reach the budget's pipeline row too
        weights = export_checkpoint(weights, tmp_path / "cal.pt", "float32", {"depth.center_depth_fit": fit})["path"]
    rows = budget(weights, str(data), "test", 4)
    assert set(rows) >= {"pipeline", "oracle", "centre error"}
    # the oracle row and chamfer_split's oracle run the completion on the same true partial clouds
    assert rows["oracle"]["cd"] == pytest.approx(split_rows(weights, str(data), "test", 4, oracle=True)["cd"], rel=1e-5)
    assert rows["pipeline"]["cd"] == pytest.approx(split_rows(weights, str(data), "test", 4)["cd"], rel=1e-5)


def test_focal_proportional_fit_matches_polyfit_and_keeps_z_proportional_to_fx():
    from experiments.calibration_fits import fit_focal_proportional

    rng = np.random.default_rng(0)
    head, focal = rng.normal(1.0, 0.2, 50), rng.normal(1.1, 0.1, 50)
    true = focal + 0.4 * (head - focal) + 0.05 + rng.normal(0, 0.01, 50)
    a, b, c = fit_focal_proportional(head, focal, true)
    slope, icpt = np.polyfit(head - focal, true - focal, 1)
    assert a == pytest.approx(slope, abs=1e-9) and c == pytest.approx(icpt, abs=1e-9) and a + b == pytest.approx(1.0)
    # fx scaled by 1.2 shifts log(2 fx / S) and the head's log z_head = log(2 fx / S) + s alike: z_c scales by 1.2
    shift = np.log(1.2)
    z = np.exp(a * head + b * focal + c)
    np.testing.assert_allclose(np.exp(a * (head + shift) + b * (focal + shift) + c) / z, 1.2)
    with pytest.raises(ValueError, match="need >= 2 views"):
        fit_focal_proportional(head[:1], focal[:1], true[:1])


def test_calibration_fits_rows_score_every_fit_on_every_set(tiny, capsys, monkeypatch):
    import calibration_fits
    from pc_from_image.training import calibration

    # A tiny untrained head only echoes 2 fx / S (pcfi calibrate refuses that design); the logs here are
    # a head that does vary, of the views' own length, so that the script's wiring is what is tested.
    def logs(model, samples, batch_size=16):
        n = len(samples)
        rng = np.random.default_rng(n)
        focal = rng.normal(1.1, 0.1, n)
        head = focal + rng.normal(0.0, 0.1, n)
        return calibration.CenterDepthLogs(head, focal, 0.3 * head + 0.8 + rng.normal(0, 0.01, n))

    monkeypatch.setattr(calibration, "center_depth_logs", logs)
    data, w = tiny
    calibration_fits.main(["--weights", str(w["joint"]), "--fit-data", str(data), "--fit-split", "test", "--items", "0", "--test", f"t={data}", "--test-items", "4"])
    out = capsys.readouterr().out
    report = json.loads(out[: out.index("\n|")])
    assert set(report["fits"]) == {"head alone", "stored fit", "new fit (pcfi calibrate)", "new fit, a + b = 1", "constant z_c = 3"}
    a, b, _ = report["fits"]["new fit, a + b = 1"]
    assert a + b == pytest.approx(1.0)
    assert len(report["errors"]) == 2 and all(len(e) == 5 and all(v >= 0 for v in e.values()) for e in report["errors"].values())
    fit_set = next(iter(report["errors"].values()))  # the fit's own views: least squares in logs beats the head alone there
    assert fit_set["new fit (pcfi calibrate)"] < fit_set["head alone"]
    assert "| mean abs(z_c / true - 1) | head alone |" in out


def test_depth_where_buckets_match_a_pixel_loop():
    import math

    import torch

    from experiments.depth_where import pixel_buckets

    g = torch.Generator().manual_seed(5)
    mask = torch.zeros(12, 12, dtype=torch.bool)
    mask[2:11, 1:9] = True
    gt = torch.rand(12, 12, generator=g) * 0.2
    gt[:, 6:] += 0.5  # a self-occlusion edge between columns 5 and 6
    got = pixel_buckets(mask, gt, edge=1.5, jump=0.1)
    for y in range(12):
        for x in range(12):
            if not mask[y, x]:
                assert got[y, x] == -1
                continue
            # distance to the nearest pixel outside the mask (the image border counts as outside)
            outside = [(yy, xx) for yy in range(-1, 13) for xx in range(-1, 13)
                       if not (0 <= yy < 12 and 0 <= xx < 12) or not mask[yy, xx]]
            dist = min(math.hypot(y - yy, x - xx) for yy, xx in outside)
            near = [float(gt[yy, xx]) for yy in range(y - 1, y + 2) for xx in range(x - 1, x + 2)
                    if 0 <= yy < 12 and 0 <= xx < 12 and mask[yy, xx]]
            want = 0 if dist <= 1.5 else 1 if max(near) - min(near) > 0.1 else 2
            assert got[y, x] == want, (y, x)
    assert {0, 1, 2} <= set(got.unique().tolist())


def test_depth_where_pools_to_depth_errors_mae(tiny):
    from experiments.depth_error import depth_errors
    from experiments.depth_where import BUCKETS, depth_where

    data, w = tiny
    rows, cats, shown, _ = depth_where(w["joint"], str(data), "test", 4, 1.5, 0.1, keep=2)
    assert sum(rows[b]["pixel_share"] for b in BUCKETS) == pytest.approx(1.0)
    assert sum(rows[b]["error_share"] for b in BUCKETS) == pytest.approx(1.0)
    ref = depth_errors(w["joint"], str(data), "test", 4)
    assert rows["all"]["mae"] == pytest.approx(ref["mae"], rel=1e-5)
    assert rows["all"]["shape"] == pytest.approx(ref["shape"], rel=1e-5)
    assert len(shown) == 2 and cats and all(v > 0 for v in cats.values())


# the primal branch (N >= F) with and without the penalty, the dual one (N < F) with it
@pytest.mark.parametrize("n, f, lam", [(40, 6, 0.0), (40, 6, 3.0), (5, 9, 3.0)])
def test_ridge_fit_matches_an_augmented_least_squares(n, f, lam):
    from experiments.offset_probe import ridge_fit

    rng = np.random.default_rng(n + f)
    x, y = rng.normal(size=(n, f)) + 2.0, rng.normal(size=n)
    w, b = ridge_fit(x, y, lam)
    # the same objective as one least-squares problem: columns [x, 1], sqrt(lam) rows on w only
    a = np.vstack([np.hstack([x, np.ones((n, 1))]), np.hstack([np.sqrt(lam) * np.eye(f), np.zeros((f, 1))])])
    ref = np.linalg.lstsq(a, np.concatenate([y, np.zeros(f)]), rcond=None)[0]
    np.testing.assert_allclose(w, ref[:f], rtol=1e-7, atol=1e-9)
    assert b == pytest.approx(ref[f], rel=1e-7, abs=1e-9)


def test_ridge_fit_rejects_bad_shapes():
    from experiments.offset_probe import ridge_fit

    with pytest.raises(ValueError, match=r"x must be \(N, F\)"):
        ridge_fit(np.zeros((4, 2)), np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="lam must be >= 0"):
        ridge_fit(np.zeros((4, 2)), np.zeros(4), -1.0)


def test_offset_probe_recovers_an_offset_the_features_hold():
    import torch

    from experiments.offset_probe import probe

    rng = np.random.default_rng(0)

    def records(n):
        out = []
        for _ in range(n):
            feats = rng.normal(size=5)
            shift = 0.3 * feats[0] - 0.2 * feats[3]
            gt = torch.tensor(rng.normal(size=7))
            out.append((feats, feats[:2], shift, gt - shift, gt))
        return out

    r = probe(records(200), records(50), 0, [1e-3, 1.0])
    assert r["offset r2"] > 0.999
    assert r["mae + true offset"] == pytest.approx(0.0, abs=1e-12)
    assert r["mae + probe offset"] < 0.01 * r["mae"]
    # features 1 hold only one of the two terms: the probe explains part of the offset, not all of it
    part = probe(records(200), records(50), 1, [1e-3, 1.0])
    assert 0.3 < part["offset r2"] < 0.95


def test_fit_views_avoid_the_scored_objects():
    from experiments.offset_probe import fit_views

    got = fit_views(30, 3, [0, 14, 29], 5)
    pool = [i for i in range(30) if i // 3 not in {0, 4, 9}]
    assert len(got) == 5 and set(got) <= set(pool) and got == sorted(got)
    assert got[0] == pool[0] and got[-1] == pool[-1]
    assert fit_views(6, 3, [0, 5], 4) == []


@pytest.fixture(scope="module")
def six_objects(tmp_path_factory):
    import dataclasses

    from evaluation_helpers import CATEGORIES, VIEWS
    from pc_from_image.data.config import SplitConfig, SynthConfig
    from pc_from_image.data.synth import synthesize

    root = tmp_path_factory.mktemp("probe") / "synth"
    base = SynthConfig()
    synthesize(root, SynthConfig(seed=1, size=32, objects_per_category=3, categories=CATEGORIES,
                                 camera=dataclasses.replace(base.camera, views=VIEWS), split=SplitConfig(train=0.0, val=0.0, rule="sorted")))
    return root


def test_offset_probe_scores_as_depth_errors_on_the_same_views(six_objects, tiny, capsys):
    import offset_probe
    from experiments.depth_error import depth_errors

    _, w = tiny
    offset_probe.main(["--data", str(six_objects), "--weights", str(w["joint"]), "--split", "test", "--fit-split", "test",
                       "--items", "2", "--train-items", "10"])
    out = capsys.readouterr().out
    report = json.loads(out[: out.index("\n}\n") + 2])
    ref = depth_errors(w["joint"], str(six_objects), "test", 2)
    for row in report["probes"].values():
        assert row["mae"] == pytest.approx(ref["mae"], rel=1e-6)
        assert row["mae + true offset"] == pytest.approx(ref["offset"], rel=1e-6)
    assert "| pool5 map flattened |" in out and report["fit views"] == 10 and report["views"] == 2


def test_offset_probe_needs_five_fit_views():
    import torch

    from experiments.offset_probe import probe

    rec = (np.zeros(3), np.zeros(2), 0.0, torch.zeros(2), torch.zeros(2))
    with pytest.raises(ValueError, match="at least 5 fit views"):
        probe([rec] * 4, [rec], 0, [1.0])
