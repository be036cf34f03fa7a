"""Device and thread selection (issue 17): ``--device``, ``--threads`` and their defaults."""

from __future__ import annotations

import argparse
import os

import pytest
import torch

from anticipation import device as D
from anticipation.cli import _checks, build_parser, main
from anticipation.errors import ConfigError


@pytest.fixture
def clean_env(monkeypatch):
    for name in (D.DEVICE_ENV, D.THREADS_ENV):
        # set first, so that monkeypatch records the variable and removes what configure()
        # writes when the test ends (delenv of an absent name records nothing)
        monkeypatch.setenv(name, "")
        monkeypatch.delenv(name)
    before = torch.get_num_threads()
    yield monkeypatch
    torch.set_num_threads(before)


@pytest.fixture
def no_gpu(monkeypatch):
    monkeypatch.setattr(D, "_cuda_available", lambda: False)


def test_cpu_and_auto_without_a_gpu_resolve_to_the_cpu(no_gpu):
    assert D.resolve_device("cpu") == torch.device("cpu")
    assert D.resolve_device(" CPU ") == torch.device("cpu")
    assert D.resolve_device("auto") == torch.device("cpu")
    assert D.resolve_device(torch.device("cpu")) == torch.device("cpu")


def test_auto_picks_cuda_when_torch_sees_a_gpu(monkeypatch):
    monkeypatch.setattr(D, "_cuda_available", lambda: True)
    assert D.resolve_device("auto") == torch.device("cuda")


def test_cuda_without_a_gpu_is_an_error_naming_the_option_and_the_choices(no_gpu):
    with pytest.raises(ConfigError, match=r"^--device: device 'cuda'; allowed: cpu, auto \("):
        D.resolve_device("cuda")
    with pytest.raises(
        ConfigError, match=r"^PixelForwardModel.fit: device 'cuda:0'; allowed: cpu, auto"
    ):
        D.resolve_device("cuda:0", where="PixelForwardModel.fit")


@pytest.mark.parametrize("bad", ["gpu", "", "cpu:1", "cuda:x", 3, 1.5])
def test_unknown_devices_are_refused_with_the_allowed_range(bad):
    with pytest.raises(ConfigError, match=r"^--device: device .*; allowed: cpu, cuda, auto$"):
        D.resolve_device(bad)


def test_the_default_device_is_the_cpu_unless_the_environment_names_one(clean_env, no_gpu):
    assert D.default_device() == torch.device("cpu")
    assert D.resolve_device(None) == torch.device("cpu")
    clean_env.setenv(D.DEVICE_ENV, "auto")
    assert D.default_device() == torch.device("cpu")
    clean_env.setenv(D.DEVICE_ENV, "tpu")
    with pytest.raises(ConfigError, match=r"^\$ANTICIPATION_DEVICE: device 'tpu'; allowed"):
        D.default_device()


def test_threads_are_integers_from_one(clean_env):
    assert D.parse_threads(2) == 2
    assert D.parse_threads("3") == 3
    for bad in (0, -1, 1.5, True, "two", None):
        with pytest.raises(ConfigError, match=r"^--threads: threads .*; allowed: an integer >= 1"):
            D.parse_threads(bad)
    assert D.default_threads() == D.DEFAULT_THREADS == 1
    clean_env.setenv(D.THREADS_ENV, "2")
    assert D.default_threads() == 2
    clean_env.setenv(D.THREADS_ENV, "0")
    with pytest.raises(ConfigError, match=r"^\$ANTICIPATION_THREADS: threads '0'"):
        D.default_threads()


def test_configure_sets_torch_threads_and_the_environment_for_workers(clean_env, no_gpu):
    dev, n = D.configure("auto", 2)
    assert (dev, n) == (torch.device("cpu"), 2)
    assert torch.get_num_threads() == 2
    assert os.environ[D.DEVICE_ENV] == "cpu"
    assert D.environment() == {D.DEVICE_ENV: "cpu", D.THREADS_ENV: "2"}
    assert D.default_threads() == 2
    D.configure(None, None)  # keeps the environment's choice
    assert torch.get_num_threads() == 2


def test_oversubscribed_cores_are_named(monkeypatch):
    monkeypatch.setattr(D, "usable_cpus", lambda: 2)
    assert D.check_threads(1, 2) is None
    warning = D.check_threads(2, 2)
    assert warning is not None and "4 threads on 2 usable core(s)" in warning


def test_device_of_reads_the_attribute_or_falls_back_to_the_cpu():
    class Model:
        device = torch.device("cpu")

    assert D.device_of(Model()) == torch.device("cpu")
    assert D.device_of(object()) == torch.device("cpu")


# ----------------------------------------------------------------------------- command line
COMPUTING = [
    ("train", "forward"),
    ("train", "denoiser"),
    ("train", "sector"),
    ("train", "ctrnn"),
    ("judge", "distance"),
    ("judge", "dead-end"),
    ("judge", "center"),
    ("plan", "goal"),
    ("drive",),
    ("reproduce",),
    ("p3", "track"),
]


def _subparser(path):
    parser = build_parser()
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return parser


@pytest.mark.parametrize("path", COMPUTING, ids=" ".join)
def test_every_computing_command_has_device_and_threads(path):
    actions = {a.dest: a for a in _subparser(path)._actions}
    assert tuple(actions["device"].choices) == D.DEVICES
    assert actions["device"].default == "auto"
    assert actions["threads"].default is None
    assert actions["device"].help and actions["threads"].help
    parser = _subparser(path)
    assert parser._option_string_actions["--threads"].type("2") == 2
    with pytest.raises(argparse.ArgumentTypeError):
        parser._option_string_actions["--threads"].type("0")


def test_the_parser_choices_equal_the_library_ones():
    assert _checks.DEVICE_CHOICES == D.DEVICES


def test_device_cuda_without_a_gpu_fails_before_the_command_runs(
    clean_env, no_gpu, tmp_path, capsys
):
    code = main(
        ["train", "sector", "--data", str(tmp_path / "none.h5"), "--out", str(tmp_path / "m")]
        + ["--device", "cuda"]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "error: --device: device 'cuda'; allowed: cpu, auto" in err
    assert D.DEVICE_ENV not in os.environ  # main puts the caller's settings back


def test_main_applies_the_options_while_the_handler_runs_and_restores_them(
    clean_env, no_gpu, tmp_path, monkeypatch
):
    seen = {}

    def handler(args):
        seen["env"] = (os.environ.get(D.DEVICE_ENV), os.environ.get(D.THREADS_ENV))
        seen["threads"] = torch.get_num_threads()
        return 0

    parser = build_parser()
    args = parser.parse_args(
        ["train", "sector", "--data", "x.h5", "--out", str(tmp_path / "m"), "--threads", "2"]
    )
    args.handler = handler
    monkeypatch.setattr("anticipation.cli.build_parser", lambda: _Fixed(args))
    before = torch.get_num_threads()
    assert main([]) == 0
    assert seen == {"env": ("cpu", "2"), "threads": 2}
    assert torch.get_num_threads() == before
    assert D.DEVICE_ENV not in os.environ and D.THREADS_ENV not in os.environ


class _Fixed:
    """A parser that returns prepared arguments (to run :func:`main` on a stub handler)."""

    def __init__(self, args):
        self.args = args

    def parse_args(self, argv):
        return self.args
