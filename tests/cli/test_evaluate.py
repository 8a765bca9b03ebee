"""`pcfi evaluate` through typer's CliRunner: tables, files, --json, one-line errors with exit code 2."""

import json
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).parents[1] / "evaluation"))

from evaluation_helpers import make_eval_checkpoint, make_eval_data  # noqa: E402
from pc_from_image.cli.app import app  # noqa: E402

runner = CliRunner(env={"COLUMNS": "200"})  # rich wraps to the terminal width
FAST = ["--device", "cpu", "--gt-points", "2048", "--emd-points", "128", "--workers", "1", "--no-progress"]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli_eval")
    data = make_eval_data(root / "data")
    return data, make_eval_checkpoint(root / "joint" / "best.pt", "joint"), make_eval_checkpoint(root / "psgn" / "last.pt", "psgn", seed=1)


def _run(*args):
    return runner.invoke(app, ["evaluate", *map(str, args)])


def test_tables_and_files(setup, tmp_path):
    data, joint, psgn = setup
    out = tmp_path / "report"
    res = _run("--weights", joint, "--weights", psgn, "--data", data, "--limit", 2, "--out", out, *FAST)
    assert res.exit_code == 0, res.output
    for needle in ["CD x1000", "EMD x1000", "IoU (32^3)", "F-score@0.01", "Depth MAE x10", "joint (joint/best.pt)", "psgn (psgn/last.pt)", "chair", "table"]:
        assert needle in res.stdout, needle
    assert "wrote" in res.stderr and str(out / "results.md") in res.stderr
    doc = json.loads((out / "results.json").read_text())
    assert [m["name"] for m in doc["methods"]] == ["joint (joint/best.pt)", "psgn (psgn/last.pt)"]
    assert [len(m["samples"]) for m in doc["methods"]] == [2, 2]
    assert doc["header"]["config"]["emd_points"] == 128 and doc["header"]["samples"] == 2
    assert (out / "results.csv").read_text().count("\n") == 1 + 2 * 6  # header + 6 blocks x 2 methods
    assert "# pcfi evaluate" in (out / "results.md").read_text()


def test_json_output_matches_the_file(setup, tmp_path):
    data, joint, _ = setup
    out = tmp_path / "r"
    res = _run("--weights", joint, "--data", data, "--limit", 1, "--json", "--out", out, *FAST)
    assert res.exit_code == 0, res.output
    printed = json.loads(res.stdout)
    stored = json.loads((out / "results.json").read_text())
    assert "samples" not in printed["methods"][0] and len(stored["methods"][0]["samples"]) == 1
    assert printed["tables"] == stored["tables"] and printed["header"] == stored["header"]


def test_synth_prefix_names_the_same_data_set_as_the_bare_folder(setup):
    data, joint, _ = setup
    bare, prefixed = (json.loads(_run("--weights", joint, "--data", d, "--limit", 1, "--json", *FAST).stdout) for d in (data, f"synth:{data}"))
    assert prefixed["tables"] == bare["tables"] and prefixed["header"]["data"] == bare["header"]["data"]


def test_bad_weights_are_one_line_errors(setup, tmp_path):
    data, joint, _ = setup
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00" * 10)
    for bad, reason in [(tmp_path / "missing.pt", "no such checkpoint file"), (junk, "not a readable checkpoint")]:
        res = _run("--weights", joint, "--weights", bad, "--data", data, *FAST)
        assert res.exit_code == 2, res.output
        assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
        assert res.stderr.startswith(f"error: {bad}: {reason}"), res.stderr


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--data", "{tmp}/nowhere"], "no such data set folder"),
        (["--data", "{tmp}"], "manifest"),
        (["--data", "pix3d:{tmp}/nowhere"], "no such Pix3D folder"),
        (["--data", "folder:{tmp}"], "--data folder:{tmp}: this command takes DIR or synth:DIR"),
        (["--split", "train"], "holds no views"),
        (["--limit", "-3"], "limit must be an integer >= 0"),
        (["--tau", "0"], "fscore_tau must be a positive distance"),
    ],
)
def test_bad_data_and_options_are_one_line_errors(setup, tmp_path, extra, message):
    data, joint, _ = setup
    extra = [e.replace("{tmp}", str(tmp_path)) for e in extra]
    args = ["--weights", joint, *(["--data", data] if "--data" not in extra else []), *extra, *FAST]
    res = _run(*args)
    assert res.exit_code == 2, res.output
    message = message.replace("{tmp}", str(tmp_path))
    assert len(res.stderr.strip().splitlines()) == 1 and message in res.stderr, res.stderr
    assert res.stderr.startswith("error: ")


def test_unwritable_out_folder(setup, tmp_path):
    data, joint, _ = setup
    blocker = tmp_path / "file.txt"
    blocker.write_text("a file, not a folder")
    res = _run("--weights", joint, "--data", data, "--limit", 1, "--out", blocker / "out", *FAST)
    assert res.exit_code == 2 and res.stderr.startswith(f"error: {blocker / 'out'}: cannot write the results"), res.stderr
