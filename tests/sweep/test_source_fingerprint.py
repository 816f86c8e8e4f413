"""A store resumed on changed code keeps its finished runs (the keys do not carry the code):
the runner says so, naming the fingerprints, so a change that alters results is not mixed in
unnoticed."""

from __future__ import annotations

from sweep_helpers import fake_command_fixture, write  # noqa: F401

from marsbullet.sweep import ResultStore, load_sweep, run_sweep
from marsbullet.sweep import store as store_mod

SWEEP = """
name = "fingerprint"
command = "fake"
seeds = 2
[grid]
x = [0.0, 1.0]
"""


def test_the_fingerprint_changes_with_the_package_source(monkeypatch, tmp_path):
    import marsbullet

    first = store_mod.source_fingerprint()
    assert len(first) == 16 and first == store_mod.source_fingerprint()  # deterministic
    pkg = tmp_path / "marsbullet"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("x = 1\n")
    monkeypatch.setattr(marsbullet, "__file__", str(pkg / "__init__.py"))
    one = store_mod.source_fingerprint()
    (pkg / "__init__.py").write_text("x = 2\n")  # one character of code
    assert store_mod.source_fingerprint() not in (one, first)


def test_a_store_resumed_on_other_source_says_so(monkeypatch, tmp_path, fake_command, capsys):
    sweep = load_sweep(write(tmp_path, SWEEP))
    out = tmp_path / "out"
    monkeypatch.setattr(store_mod, "source_fingerprint", lambda: "aaaaaaaaaaaaaaaa")
    run_sweep(sweep, out, workers=1, progress=False)
    starts = [e for e in ResultStore(out).manifest() if e["event"] == "start"]
    assert starts[-1]["versions"]["marsbullet_source"] == "aaaaaaaaaaaaaaaa"
    capsys.readouterr()
    run_sweep(sweep, out, workers=1, progress=False)  # same source: nothing to say
    assert "other marsbullet source" not in capsys.readouterr().err

    monkeypatch.setattr(store_mod, "source_fingerprint", lambda: "bbbbbbbbbbbbbbbb")
    result = run_sweep(sweep, out, workers=1, progress=False)
    err = capsys.readouterr().err
    assert result.skipped == len(sweep.tasks)  # kept, not re-run ...
    assert "other marsbullet source (aaaaaaaaaaaaaaaa; now bbbbbbbbbbbbbbbb)" in err  # ... said


def test_source_changes_lists_other_fingerprints_oldest_first():
    entries = [
        {"event": "start", "versions": {"marsbullet_source": "a"}},
        {"event": "end"},
        {"event": "start", "versions": {}},  # a store made before fingerprints
        {"event": "start", "versions": {"marsbullet_source": "b"}},
        {"event": "start", "versions": {"marsbullet_source": "a"}},
        {"event": "start", "versions": {"marsbullet_source": "c"}},
    ]
    assert store_mod.source_changes(entries, "c") == ["a", "b"]
    assert store_mod.source_changes(entries[:2], "a") == []


def test_a_checkout_and_a_wheel_of_the_same_files_have_one_fingerprint(monkeypatch, tmp_path):
    import marsbullet
    import marsbullet.core.assets as assets_mod

    def layout(root, wheel: bool):
        pkg = root / "marsbullet"
        (pkg / "core").mkdir(parents=True)
        (pkg / "__init__.py").write_text("x = 1\n")
        (pkg / "core" / "a.py").write_text("y = 2\n")
        assets = (pkg if wheel else root) / "assets"
        (assets / "urdf").mkdir(parents=True)
        (assets / "urdf" / "rover.urdf").write_text("<robot/>\n")
        return pkg, assets

    prints = []
    for name, wheel in (("checkout", False), ("wheel", True)):
        pkg, assets = layout(tmp_path / name, wheel)
        monkeypatch.setattr(marsbullet, "__file__", str(pkg / "__init__.py"))
        monkeypatch.setattr(assets_mod, "assets_root", lambda a=assets: a)
        prints.append(store_mod.source_fingerprint())
        (assets / "urdf" / "rover.urdf").write_text("<robot name='b'/>\n")  # an asset edited
        prints.append(store_mod.source_fingerprint())
    assert prints[0] == prints[2] and prints[1] == prints[3]  # layout does not matter ...
    assert prints[0] != prints[1]  # ... the assets' content does


def _tiny_tree(monkeypatch, root):
    import marsbullet
    import marsbullet.core.assets as assets_mod

    pkg, assets = root / "marsbullet", root / "assets"
    (pkg / "core").mkdir(parents=True)
    (assets / "urdf").mkdir(parents=True)
    (pkg / "__init__.py").write_text("x = 1\n")
    (pkg / "core" / "a.py").write_text("y = 2\n")
    (assets / "urdf" / "rover.urdf").write_text("<robot/>\n")
    monkeypatch.setattr(marsbullet, "__file__", str(pkg / "__init__.py"))
    monkeypatch.setattr(assets_mod, "assets_root", lambda: assets)
    return pkg, assets


def test_the_fingerprint_of_a_fixed_tree_is_pinned(monkeypatch, tmp_path):
    # stores made earlier compare against fingerprints spelt this way (the path prefixes
    # "marsbullet/" and "assets/", each file's SHA-256): a change of spelling would make every
    # store resumed on unchanged code report other source
    import hashlib

    _tiny_tree(monkeypatch, tmp_path)
    digest = hashlib.sha256()
    for rel, data in (
        ("marsbullet/__init__.py", b"x = 1\n"),
        ("marsbullet/core/a.py", b"y = 2\n"),
        ("assets/urdf/rover.urdf", b"<robot/>\n"),
    ):  # package files first, each by its path and its content's SHA-256
        digest.update(rel.encode())
        digest.update(hashlib.sha256(data).hexdigest().encode())
    assert store_mod.source_fingerprint() == digest.hexdigest()[:16] == "465b114c225bcae9"


def test_only_source_and_data_files_count(monkeypatch, tmp_path):
    pkg, _ = _tiny_tree(monkeypatch, tmp_path)
    first = store_mod.source_fingerprint()
    (pkg / "README.md").write_text("notes\n")  # not a source suffix
    (pkg / "core" / "a.pyc").write_bytes(b"\x00bytecode")
    (pkg / "cache.py").mkdir()  # a folder with a source suffix
    assert store_mod.source_fingerprint() == first
    (pkg / "core" / "b.py").write_text("z = 3\n")
    assert store_mod.source_fingerprint() != first


def test_an_unreadable_source_file_gives_unknown(monkeypatch, tmp_path):
    from pathlib import Path

    _tiny_tree(monkeypatch, tmp_path)

    def refuse(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", refuse)
    assert store_mod.source_fingerprint() == "unknown"
