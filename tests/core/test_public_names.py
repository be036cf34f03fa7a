"""Each package's curated public names resolve, and importing a package stays cheap."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import pytest

PACKAGES = [
    "anticipation.models",
    "anticipation.denoise",
    "anticipation.simulate",
    "anticipation.sensing",
    "anticipation.world",
    "anticipation.explore",
    "anticipation.act",
]
A_SUBMODULE = {
    "anticipation.models": "pixel_mlp",
    "anticipation.denoise": "patches",
    "anticipation.simulate": "rollout",
    "anticipation.sensing": "retina",
    "anticipation.world": "scene",
    "anticipation.explore": "dataset",
    "anticipation.act": "loop",
}


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves_to_its_defining_module(package):
    mod = importlib.import_module(package)
    assert mod.__all__ == sorted(mod.__all__) and mod.__all__
    assert dir(mod) == mod.__all__
    for name in mod.__all__:
        value = getattr(mod, name)
        from_import = {}
        exec(f"from {package} import {name} as value", from_import)  # the documented spelling
        assert from_import["value"] is value


@pytest.mark.parametrize("package", PACKAGES)
def test_unknown_names_raise_attribute_error_and_submodules_still_import(package):
    mod = importlib.import_module(package)
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        mod.not_a_name  # noqa: B018
    namespace = {}
    exec(f"from {package} import {A_SUBMODULE[package]} as sub", namespace)
    assert namespace["sub"].__name__ == f"{package}.{A_SUBMODULE[package]}"


def test_importing_the_packages_imports_no_numpy_or_torch():
    code = (
        "import json, sys\n"
        + "".join(f"import {p}\n" for p in PACKAGES)
        + "print(json.dumps(sorted(m for m in ('numpy', 'torch', 'scipy') if m in sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip()) == []
