"""``reproduce --out`` is checked before any work, like every other command's output (issue 20).

A file there, a path under a file, or a place where nothing can be written exits with status 2
and one line naming ``--out``, before an experiment module is even looked at; an existing
directory (the cache of earlier runs) is accepted.
"""

from __future__ import annotations

import pytest

from anticipation.cli import main
from anticipation.cli.reproduce import check_out_dir
from anticipation.errors import ConfigError


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if reproduce starts working (selection or the driver itself)."""
    import anticipation.cli.reproduce as cli_reproduce
    import anticipation.experiments.driver.reproduce as driver

    def forbidden(*args, **kwargs):
        raise AssertionError("reproduce started working before --out was checked")

    monkeypatch.setattr(driver, "reproduce", forbidden)
    monkeypatch.setattr(cli_reproduce, "_only_for_forward_models", forbidden)


def _cases(tmp_path):
    a_file = tmp_path / "a-file"
    a_file.write_text("not a directory\n")
    results_dir = tmp_path / "run"
    (results_dir / "results.json").mkdir(parents=True)
    return [
        (a_file, "is a file; expected a directory path"),
        (a_file / "sub", "is not a directory; choose another path"),
        (results_dir, "results.json: is a directory; expected a file path"),
        # /proc takes no new files, not even from root (a read-only place that needs no mount)
        ("/proc/anticipation-reproduce-out", "cannot write in /proc"),
    ]


def test_bad_out_exits_2_before_any_work(tmp_path, capsys, no_work):
    for out, message in _cases(tmp_path):
        args = ["reproduce", "--scale", "tiny", "--only", "p2.fig4", "--out", str(out)]
        assert main([*args, "--workers", "1", "--quiet"]) == 2, out
        err = capsys.readouterr().err
        assert err.startswith("anticipation: error: --out ") and message in err, err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_new_and_existing_directories_are_accepted(tmp_path):
    check_out_dir(str(tmp_path / "new" / "run"))  # created later by the run
    existing = tmp_path / "existing"
    (existing / "cache").mkdir(parents=True)
    (existing / "results.json").write_text("{}\n")  # an earlier run's results are replaced
    check_out_dir(str(existing))
    assert sorted(p.name for p in existing.iterdir()) == ["cache", "results.json"]  # no probe


def test_an_unwritable_existing_directory_is_refused(tmp_path, monkeypatch):
    existing = tmp_path / "existing"
    existing.mkdir()
    import tempfile

    real = tempfile.NamedTemporaryFile

    def refuse_inside(*args, dir=None, **kwargs):  # root may write anywhere: simulate EACCES
        if dir is not None and str(dir) == str(existing):
            raise PermissionError(13, "Permission denied")
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "NamedTemporaryFile", refuse_inside)
    with pytest.raises(ConfigError, match=r"cannot write in .*existing \(Permission denied\)"):
        check_out_dir(str(existing))
