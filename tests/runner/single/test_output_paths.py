"""Output paths are checked before any work: `cf run --out` and `cf study --out` on a path that cannot take
files exit 2 with one clear line and write nothing; and the other bad inputs of the runner's commands."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from runner.output_folder import check_writable
from tests.runner.studies.test_study import small_study
from tests.test_cli import _run
from xhgp.errors import UserError
from xhgp.synth.resim_bundle import FORMAT, NET, RESIM_DIR, ROUTES, VTYPES, open_bundle

ROOT = Path(__file__).resolve().parents[3]
IDENTITY = ROOT / "scenarios" / "examples" / "identity_edits.yaml"


@pytest.fixture
def immutable(tmp_path):
    """A folder nobody may write to, root included (chattr +i), or a skip where the file system lacks it."""
    folder = tmp_path / "immutable"
    folder.mkdir()
    chattr = shutil.which("chattr")
    if chattr is None or subprocess.run([chattr, "+i", str(folder)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not available on this file system")
    yield folder
    subprocess.run([chattr, "-i", str(folder)], check=True)


def bad_outputs(tmp_path: Path, immutable: Path) -> dict[str, Path]:
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    return {
        "a file": a_file,
        "under a file": a_file / "sub",
        "/proc": Path("/proc/xhgp-out"),
        "an immutable folder": immutable,
        "under an immutable folder": immutable / "sub",
    }


def test_check_writable_names_each_kind_of_bad_path_and_leaves_nothing_behind(tmp_path, immutable):
    for kind, out in bad_outputs(tmp_path, immutable).items():
        with pytest.raises(UserError, match=f"cannot write the reports to {out}") as exc:
            check_writable(out, "the reports")
        assert "\n" not in str(exc.value), kind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "immutable"]
    fresh = tmp_path / "new" / "deeper"
    check_writable(fresh, "the reports")  # a good path: nothing is left there either
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("command", ["run", "study"])
def test_a_bad_out_exits_2_with_one_line_before_any_work(tmp_path, immutable, demo_cache, command):
    target = IDENTITY if command == "run" else small_study(tmp_path, limit=1)
    for kind, out in bad_outputs(tmp_path, immutable).items():
        proc = _run(
            [
                "cf",
                command,
                str(target),
                "--out",
                str(out),
                "--quiet" if command == "study" else "--no-figures",
            ],
            demo_cache,
        )
        assert proc.returncode == 2, (kind, proc.stderr)
        lines = [line for line in proc.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and "cannot write" in lines[0] and "Traceback" not in proc.stderr, (
            kind,
            lines,
        )
        assert "not a readable SQLite database" not in proc.stderr
    assert not list(immutable.iterdir())


def test_noise_seeds_have_a_documented_bound(tmp_path, demo_cache):
    proc = _run(
        ["cf", "run", str(IDENTITY), "--noise-seeds", "10000", "--out", str(tmp_path / "o")], demo_cache
    )
    assert proc.returncode == 2 and "expected a number from 0 to 20, got 10000" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_re_simulation_folder_that_holds_the_wrong_thing_says_what_it_holds(tmp_path):
    folder = tmp_path / "root" / RESIM_DIR
    folder.mkdir(parents=True)
    for name in (NET, ROUTES, VTYPES):
        (folder / name).write_text("<x/>")
    (folder / "simulation.json").write_text(json.dumps({"format": FORMAT, "seed": 0}))
    (folder / "agents.json").write_text("[1, 2]")
    with pytest.raises(UserError, match=r"agents\.json holds a JSON list, expected an object"):
        open_bundle(folder.parent)
    shutil.rmtree(folder)
    folder.write_text("not a folder")
    with pytest.raises(UserError, match="is a file, not the re-simulation folder"):
        open_bundle(folder.parent)
