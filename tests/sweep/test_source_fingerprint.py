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
