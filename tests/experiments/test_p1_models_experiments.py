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

    steps = fig7.Fig7Config.for_scale("tiny").steps
    res = registered()["p1.fig7"].run(ctx)
    json.dumps(res.to_json())
    pix = res.values["pixel_mse"]
    want = {"raw", "q=0", "q=1", "q=5", "q=20", fig7.P1_LITERAL, fig7.GATED, "unchanged"}
    assert set(pix) == want
    assert res.values["prediction_noise"] > 0  # measured on the held-out intervals
    assert all(len(v) == steps + 1 for v in pix.values())
    assert pix["raw"][0] == pytest.approx(0.0)
    assert len(res.targets) == 3  # the last: the novelty-gated denoiser (beyond P1)
    assert res.targets[2].measured == res.values["q5_gated_vanished_rate"]
    assert "beyond P1" in res.targets[2].caveat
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
