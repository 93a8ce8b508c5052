"""`xhgp cf run --watch`: a saved file runs again with the warm runner, a file saved with an error shows the
located error and the watch goes on, a saved parent (`extends`) re-runs its children, and the file events
come from watchfiles."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest

from runner.single.run import Runner
from runner.single.watch import extended_files, file_changes, watch

ROOT = Path(__file__).resolve().parents[3]
IDENTITY = ROOT / "scenarios" / "examples" / "identity_edits.yaml"


def test_a_saved_file_runs_again_and_an_error_does_not_stop_the_watch(tmp_path, demo_cache, capsys):
    path = tmp_path / "mine.yaml"
    path.write_text(IDENTITY.read_text())
    runner = Runner.from_checkpoint(noise_seeds=1, resimulate=False)
    report = tmp_path / "out" / "identity-edits" / "report.json"

    def saves():
        assert json.loads(report.read_text())["outcome"] == "passed"  # the first run wrote its report
        path.write_text(IDENTITY.read_text().replace("recall: 100 %", "recall: 100 kg", 1))
        yield {path.resolve()}
        path.write_text(IDENTITY.read_text() + "  - {quantity: mass_moved, above: 0.5}\n")
        yield {path.resolve()}

    status = watch([path], tmp_path / "out", runner, saves(), figures=False)
    out, err = capsys.readouterr()
    assert "mine.yaml:19:5: error: edits[2].recall: unknown unit 'kg'" in err and "still watching" in err
    assert out.count("ran again in") == 2  # the located error did not stop the watch
    assert status == 1 and json.loads(report.read_text())["outcome"] == "failed"  # the last save's run


def test_saving_a_parent_file_runs_its_children(tmp_path, demo_cache, capsys):
    base = tmp_path / "base.yaml"
    base.write_text(IDENTITY.read_text())
    child = tmp_path / "child.yaml"
    child.write_text("version: 1\nextends: base.yaml\nname: child\n")
    assert extended_files(child) == {base.resolve()}
    runner = Runner.from_checkpoint(noise_seeds=0, resimulate=False)
    watch([child], tmp_path / "out", runner, iter([{base.resolve()}]))
    out = capsys.readouterr().out
    assert f"{child}: ran again in" in out and "wrote 1 figure(s)" in out  # the figure after the summary
    folder = tmp_path / "out" / "child"
    (png,) = folder.glob("*.png")
    assert f"]({png.name})" in (folder / "report.md").read_text()


def test_watchfiles_reports_a_saved_file(tmp_path):
    path = tmp_path / "a.yaml"
    path.write_text("version: 1\n")
    stop, seen = threading.Event(), []

    def listen():
        for changed in file_changes([path], stop_event=stop):
            seen.append(changed)
            stop.set()

    thread = threading.Thread(target=listen, daemon=True)
    thread.start()
    for _ in range(50):  # save until the watcher, which starts asynchronously, has seen one
        time.sleep(0.2)
        path.write_text(f"version: 1\n# {time.time()}\n")
        if seen:
            break
    stop.set()
    thread.join(timeout=10)
    assert seen and seen[0] == {path.resolve()}


def test_watch_and_golden_do_not_go_together(tmp_path, demo_cache):
    from tests.test_cli import _run

    proc = _run(["cf", "run", str(IDENTITY), "--watch", "--golden", str(tmp_path)], demo_cache)
    assert proc.returncode == 2 and "--watch re-runs files" in proc.stderr


BAD_SAVES = {
    "an undecodable byte": (IDENTITY.read_bytes() + b"\n# \xff\xfe\n", "is not UTF-8"),
    "nesting 100k deep": (b"version: 1\nx: " + b"[" * 100_000 + b"]" * 100_000 + b"\n", "nested more than"),
    "a NUL in extends": (b'version: 1\nextends: "a\\0b"\nname: x\n', "cannot use this path"),
    "an overlong extends": (b'version: 1\nextends: "' + b"a" * 300 + b'.yaml"\nname: x\n', "too long"),
    "a -0.0 deviation": (
        IDENTITY.read_bytes() + b"sweep: {n: {normal: {mean: 0, std: -0.0}, samples: 2}}\n",
        None,  # valid: a deviation of zero
    ),
    "a 250-character name": (
        IDENTITY.read_bytes().replace(b"name: identity-edits", b"name: " + b"a" * 250),
        "longer than 128 characters",
    ),
}


@pytest.fixture(scope="module")
def quick_runner(demo_cache):
    return Runner.from_checkpoint(noise_seeds=0, resimulate=False)


@pytest.mark.parametrize("kind", sorted(BAD_SAVES))
def test_no_saved_file_ends_the_watch(tmp_path, quick_runner, capsys, kind):
    data, message = BAD_SAVES[kind]
    path = tmp_path / "mine.yaml"
    path.write_bytes(IDENTITY.read_bytes())

    def saves():
        path.write_bytes(data)
        assert isinstance(extended_files(path), set)  # what the watcher asks of every save
        yield {path.resolve()}
        path.write_bytes(IDENTITY.read_bytes())
        yield {path.resolve()}

    status = watch([path], tmp_path / "out", quick_runner, saves(), figures=False)
    out, err = capsys.readouterr()
    assert out.count("ran again in") == 2 and status == 0  # the watch went on to the good save
    if message is not None:
        assert message in err and "still watching" in err and "mine.yaml:" in err, err


def test_a_bug_met_by_one_save_is_reported_and_the_watch_goes_on(tmp_path, quick_runner, capsys, monkeypatch):
    from runner.single import watch as watch_module

    path = tmp_path / "mine.yaml"
    path.write_bytes(IDENTITY.read_bytes())
    real = watch_module.run_files
    calls = []

    def flaky(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("a bug")
        return real(*args, **kwargs)

    monkeypatch.setattr(watch_module, "run_files", flaky)
    status = watch(
        [path], tmp_path / "out", quick_runner, iter([{path.resolve()}, {path.resolve()}]), figures=False
    )
    err = capsys.readouterr().err
    assert "internal error" in err and "RuntimeError: a bug" in err and "still watching" in err
    assert len(calls) == 3 and status == 0
