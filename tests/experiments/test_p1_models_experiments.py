import json
import math

import numpy as np
import pytest

from anticipation.experiments.base import RunContext, registered


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    return RunContext(
        out_dir=tmp_path_factory.mktemp("p1models"), scale="tiny", seed=0, progress=False
    )


def test_pipeline_stages_are_cached_and_loadable(ctx):
    from anticipation.denoise.patches import PatchDenoiser
    from anticipation.experiments.p1 import _pipeline as pipe
    from anticipation.models.pixel_mlp import PixelForwardModel

    fwd = pipe.p1_forward(ctx, run=0)
    assert pipe.p1_forward(ctx, run=0) == fwd  # second call: the cached artifact
    model = PixelForwardModel.load(fwd)
    assert model.epochs == pipe.FORWARD_SIZES["tiny"]["epochs"]
    train, held = pipe.p1_split(ctx)
    assert not set(np.unique(train.sequence)) & set(np.unique(held.sequence))
    den = PatchDenoiser.load(pipe.p1_denoiser(ctx, run=0, q=2))
    assert den.n_components == 2
    assert pipe.p1_denoiser(ctx, run=0, q=2) != pipe.p1_denoiser(ctx, run=0, q=3)


def test_onestep_experiment(ctx):
    import anticipation.experiments.p1.onestep  # noqa: F401

    res = registered()["p1.onestep"].run(ctx)
    out = res.to_json()
    json.dumps(out)
    rows = {r["class"]: r for r in res.values["per_class"]}
    assert "standing still" in rows and "rotation" in rows
    for r in rows.values():
        assert r["mse_model"] >= 0 and math.isfinite(r["mse_model"])
    # the ego-motion baseline beats "unchanged" for moving classes (it knows the geometry)
    assert rows["rotation"]["mse_ego_motion"] < rows["rotation"]["mse_unchanged"]
    assert isinstance(out["targets"][0]["meets_target"], bool)
    for fig in res.figures:
        assert (ctx.out_dir / fig.path).is_file()


def test_fig7_experiment(ctx):
    import anticipation.experiments.p1.fig7 as fig7

    res = registered()["p1.fig7"].run(ctx)
    json.dumps(res.to_json())
    pix = res.values["pixel_mse"]
    assert set(pix) == {"raw", "q=0", "q=1", "q=5", "q=20", fig7.P1_LITERAL, "unchanged"}
    assert res.values["prediction_noise"] > 0  # measured on the held-out intervals
    assert all(len(v) == fig7.STEPS + 1 for v in pix.values())
    assert pix["raw"][0] == pytest.approx(0.0)
    assert len(res.targets) == 2
    assert 0.0 <= res.values["one_step_vanished_rate"] <= 1.0
    assert "q=5" in res.values["vanished_by_blob_size"]
    floors = res.values["per_step_vanished_rate"]
    assert floors["forward step from the truth"] == res.values["one_step_vanished_rate"]
    assert len(floors) == 3 and all(0.0 <= v <= 1.0 for v in floors.values())
    where = res.values["q5_faded_where"]
    faded = res.values["vanished_kinds"]["q=5"]["faded"]
    assert where["faded_in_forward_step"] + where["erased_by_denoiser"] == pytest.approx(faded)
    for fig in res.figures:
        assert (ctx.out_dir / fig.path).is_file()


def test_blob_matching_on_hand_made_images():
    from anticipation.experiments.p1.fig7 import blobs, match_blobs

    img = np.zeros((40, 40))
    img[5:8, 5:8] = 1.0
    img[20:23, 30:33] = 1.0
    true = blobs(img)
    np.testing.assert_allclose(sorted(true.tolist()), [[6, 6], [21, 31]])
    merged = img.copy()
    merged[5:23, 5:33] = 1.0  # one big blob covering both
    m = match_blobs(blobs(merged), true)
    assert m["vanished"] >= 1
    shifted = np.roll(img, 1, axis=1)
    m = match_blobs(blobs(shifted), true)
    assert m["vanished"] == 0 and m["spurious"] == 0
    assert m["centroid_err_sum"] == pytest.approx(2.0)


def test_vanished_by_size_on_hand_made_images():
    from anticipation.experiments.p1.fig7 import vanished_by_size

    truth = np.zeros((1, 2, 40, 40))
    truth[0, 1, 5:7, 5:7] = 1.0  # a 4 px (far) blob
    truth[0, 1, 20:25, 20:25] = 1.0  # a 25 px (near) blob
    pred = truth.copy()
    pred[0, 1, 5:7, 5:7] = 0.3  # the far one faded
    out = vanished_by_size(pred, truth)
    assert out["2-7 px"] == {"true_blobs": 1, "vanished_fraction": 1.0}
    assert out[">= 16 px"] == {"true_blobs": 1, "vanished_fraction": 0.0}
    assert out["8-15 px"]["true_blobs"] == 0


def test_vanished_kinds_tells_fading_from_merging():
    from anticipation.experiments.p1.fig7 import vanished_kinds

    truth = np.zeros((1, 2, 40, 40))
    truth[0, 1, 5:8, 5:8] = 1.0  # blob A
    truth[0, 1, 5:8, 11:14] = 1.0  # blob B, 6 px to the right of A
    truth[0, 1, 30:33, 30:33] = 1.0  # blob C
    pred = truth.copy()
    pred[0, 1, 5:8, 8:11] = 1.0  # a bridge: A and B become one blob centred between them
    pred[0, 1, 30:33, 30:33] = 0.3  # C faded
    out = vanished_kinds(pred, truth)
    assert out["true_blobs"] == 3
    # the merged blob's centroid (6, 9) is within the gate of one of A, B: the other is lost
    assert out["merged_or_moved"] == pytest.approx(1 / 3)
    assert out["faded"] == pytest.approx(1 / 3)
    assert vanished_kinds(truth, truth) == {"true_blobs": 3, "faded": 0.0, "merged_or_moved": 0.0}


def test_faded_where_tells_the_forward_step_from_the_denoiser():
    from anticipation.experiments.p1.fig7 import faded_where

    truth = np.zeros((1, 2, 40, 40))
    truth[0, 1, 5:8, 5:8] = 1.0  # A: the forward model already lost it
    truth[0, 1, 20:23, 20:23] = 1.0  # B: predicted, then erased by the denoiser
    truth[0, 1, 30:33, 5:8] = 1.0  # C: kept
    pre = truth.copy()
    pre[0, 1, 5:8, 5:8] = 0.3
    post = pre.copy()
    post[0, 1, 20:23, 20:23] = 0.0
    out = faded_where(pre, post, truth)
    assert out == {
        "true_blobs": 3,
        "faded_in_forward_step": pytest.approx(1 / 3),
        "erased_by_denoiser": pytest.approx(1 / 3),
    }
    assert faded_where(truth, truth, truth)["erased_by_denoiser"] == 0.0
