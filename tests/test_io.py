"""Safe output files: atomic, exclusive temporaries that never follow a symlink, umask permissions, strict JSON."""

import json
import os
import stat

import pytest

from jaxprop import plots
from jaxprop.data import atomic_write, atomic_write_text, dumps_strict


def test_symlink_beside_the_target_is_never_followed(tmp_path):
    # An attacker plants symlinks at every name the old writer used (".NAME.tmp.png", ".fig.tmp.png", ...) and at
    # a guessable mkstemp-style prefix; the victim file outside the output folder must keep its bytes.
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    for name in (".fig2.tmp.png", ".fig2.png.tmp", ".fig2.png..tmp"):
        (out / name).symlink_to(victim)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure()
    plots.save_figure(fig, out / "fig2.png")
    assert victim.read_text() == "precious"
    assert (out / "fig2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # a real PNG, written where asked


def test_symlink_at_the_target_is_replaced_not_written_through(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    target = tmp_path / "result.json"
    target.symlink_to(victim)
    atomic_write_text(target, "{}\n")
    assert victim.read_text() == "precious"
    assert not target.is_symlink() and target.read_text() == "{}\n"


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_permissions_follow_the_umask(tmp_path, mask):
    old = os.umask(mask)
    try:
        path = atomic_write_text(tmp_path / "r.json", "{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask


def test_directory_target_is_refused(tmp_path):
    with pytest.raises(IsADirectoryError, match="is a directory"):
        atomic_write_text(tmp_path, "x")


def test_error_during_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "r.json"
    path.write_text("old")

    def boom(f):
        f.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(path, boom)
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_strict_json_has_null_not_nan():
    text = dumps_strict({"a": float("nan"), "b": [1.0, float("inf")], "c": (float("-inf"),), "d": 2})
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": [1.0, None], "c": [None], "d": 2}
