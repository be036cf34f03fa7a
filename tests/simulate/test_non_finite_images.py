"""Non-finite mental images are refused, never judged (issue 20).

A forward model with finite but huge weights (±3e38) loads (only NaN/Inf weights are refused
when loading), but its predictions overflow: the audit measured 4.8 % NaN and 33 % Inf pixels,
and ``judge distance`` still exited 0 with a verdict. The anticipator checks every step's
images (one ``isfinite`` per step, or per rollout) and raises a ``ModelFileError`` naming the
model directory.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file

from _p1_synthetic import make_dataset
from anticipation.errors import ConfigError, ModelFileError
from anticipation.models.pixel_mlp import PixelForwardModel
from anticipation.simulate import Anticipator, load_anticipator
from anticipation.simulate.plans import DistancePlan

HUGE = 3e38
SCENES = Path(__file__).resolve().parents[2] / "src" / "anticipation" / "world" / "scenes"


@pytest.fixture(scope="module")
def data():
    return make_dataset(np.random.default_rng(3), n_sequences=6, steps=4)


@pytest.fixture(scope="module")
def models(data, tmp_path_factory):
    """``(good, huge)`` model directories: ``huge`` is ``good`` with weights of ±3e38."""
    root = tmp_path_factory.mktemp("models")
    PixelForwardModel(epochs=2, progress=False, seed=0).fit(data).save(root / "good" / "forward")
    PixelForwardModel(epochs=2, progress=False, seed=0).fit(data).save(root / "huge" / "forward")
    forward = root / "huge" / "forward"
    weights = forward / "weights.safetensors"
    tensors = load_file(str(weights))
    for name in ("weights_in", "weights_out"):
        t = tensors[name]
        tensors[name] = torch.where(t >= 0, HUGE, -HUGE).to(t.dtype)
    save_file(tensors, str(weights))
    manifest = json.loads((forward / "manifest.json").read_text())
    manifest["weights_sha256"] = hashlib.sha256(weights.read_bytes()).hexdigest()
    (forward / "manifest.json").write_text(json.dumps(manifest))
    return root / "good", root / "huge"


def test_huge_weights_load_but_their_images_are_refused(models, data):
    _, huge = models
    sim = load_anticipator(huge / "forward")  # finite weights: the file itself is valid
    assert torch.isfinite(sim.forward.weights_in_).all()
    image, command = data.frames[:3], data.commands[:3]
    raw = sim.forward.predict(torch.as_tensor(image), torch.as_tensor(command))
    assert not torch.isfinite(raw).all()  # what the plans judged from before
    message = rf"^{huge / 'forward'}: the forward model produced non-finite images"
    with pytest.raises(ModelFileError, match=message):
        sim.step(image, command)
    with pytest.raises(ModelFileError, match=message):
        sim.rollout(image[0], [(40, 40)] * 4)
    with pytest.raises(ModelFileError, match=message):
        sim.rollout(image[0], [(40, 40)] * 4, keep=False)


def test_a_plan_refuses_instead_of_judging(models, data):
    good, huge = models
    sectors = lambda images: np.full((len(images), 3), 30.0)  # noqa: E731 - never stops
    plan = DistancePlan(max_steps=3)
    result = plan.run(load_anticipator(good / "forward"), data.frames[:1], sectors)
    assert int(result.steps[0]) == 3  # the finite model runs its three steps
    with pytest.raises(ModelFileError, match="non-finite images"):
        plan.run(load_anticipator(huge / "forward"), data.frames[:1], sectors)


def test_the_denoiser_is_named_when_it_turns_finite_images_into_nan(models, data):
    good, _ = models

    class Overflowing:
        def transform(self, images):
            return images * torch.tensor(float("inf"))

    sim = Anticipator(load_anticipator(good / "forward").forward, Overflowing(), source="M")
    with pytest.raises(ModelFileError, match="^M: the denoiser used with this forward model"):
        sim.step(data.frames[:2], data.commands[:2])
    with pytest.raises(ModelFileError, match="^M: the denoiser used with this forward model"):
        sim.rollout(data.frames[0], [(40, 40)] * 3)


def test_finite_models_and_inputs(models, data):
    good, _ = models
    sim = load_anticipator(good / "forward")
    out = sim.rollout(data.frames[:2], [(40, 40), (-40, 40)])
    assert out.shape == (2, 3, 40, 40) and torch.isfinite(out).all()
    bad = data.frames[:1].copy()
    bad[0, 3, 4] = np.nan
    with pytest.raises(ConfigError, match="the images given hold NaN or Inf"):
        sim.step(bad, data.commands[:1])
    with pytest.raises(ConfigError, match="the images given hold NaN or Inf"):
        sim.rollout(bad[0], [(40, 40)])
    unnamed = Anticipator(sim.forward, source=None)
    unnamed.forward = load_anticipator(models[1] / "forward").forward
    with pytest.raises(ModelFileError, match=r"^Anticipator \(PixelForwardModel\): the forward"):
        unnamed.step(data.frames[:1], data.commands[:1])


def test_judge_distance_exits_2_naming_the_model_directory(models, tmp_path):
    _, huge = models
    scene = sorted((SCENES / "p1-distance").glob("*.yaml"))[0]
    command = [sys.executable, "-m", "anticipation", "judge", "distance", str(scene)]
    command += ["--models", str(huge), "--max-steps", "5"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(command, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 2, (proc.stdout, proc.stderr[-2000:])
    error = proc.stderr.strip().splitlines()[-1]
    assert error.startswith(f"anticipation: error: {huge / 'forward'}: the forward model produced")
    assert "non-finite images" in error and "Traceback" not in proc.stderr
    assert proc.stdout == ""  # no verdict
