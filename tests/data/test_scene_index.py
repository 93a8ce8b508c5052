"""The start-up index (issue 21, section 1): a second start serves splits, Scenes and map areas from disk
without the devkit, equal to what the devkit makes; a changed dataset or a damaged entry is never served."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from xhgp.data.provider import SceneProvider
from xhgp.data.scene_index import SceneIndex


@pytest.fixture
def private_index(monkeypatch, tmp_path):
    monkeypatch.setenv("XHGP_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache" / "index"


def _token(provider: SceneProvider, root) -> str:
    return provider.dataset(str(root)).splits["mini_val"][0]


def test_a_second_start_serves_the_devkits_scene_without_loading_the_devkit(demo_root, private_index):
    first = SceneProvider(str(demo_root))
    token = _token(first, demo_root)
    made = first.scene(token)
    areas = first.dataset().areas(made.map_name)
    assert first.dataset()._nusc is not None  # the first start extracted through the devkit
    (directory,) = private_index.iterdir()
    assert (directory / "splits.json").is_file() and (directory / "scenes" / f"{token}.json.gz").is_file()

    second = SceneProvider(str(demo_root))
    served = second.scene(token)
    again = second.dataset().areas(made.map_name)
    assert second.dataset()._nusc is None  # nothing loaded the tables
    assert served.to_json() == made.to_json()
    assert second.dataset().splits == first.dataset().splits
    assert again.canvas == areas.canvas and again.drivable.equals_exact(areas.drivable, 0.0)
    here = np.asarray(made.focal.translation)
    for xy in (here, here + np.array([0.0, 30.0]), np.array([5.0, 5.0])):
        assert again.on_drivable(xy) == areas.on_drivable(xy)
        assert again.distance_to_map(xy) == areas.distance_to_map(xy)


def test_a_changed_dataset_gets_a_new_index(demo_root, private_index, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(demo_root, copy)
    SceneProvider(str(copy)).scene(_token(SceneProvider(str(copy)), copy))
    before = {p.name for p in private_index.iterdir()}
    table = copy / "v1.0-mini" / "sample_annotation.json"
    os.utime(table, ns=(table.stat().st_atime_ns, table.stat().st_mtime_ns + 10**9))
    provider = SceneProvider(str(copy))
    provider.scene(_token(provider, copy))
    assert provider.dataset()._nusc is not None  # re-extracted through the devkit
    assert len({p.name for p in private_index.iterdir()} - before) == 1


def test_a_damaged_entry_is_made_again(demo_root, private_index):
    provider = SceneProvider(str(demo_root))
    token = _token(provider, demo_root)
    made = provider.scene(token)
    provider.dataset().areas(made.map_name)
    index = SceneIndex(demo_root, "v1.0-mini")
    (index.directory / "scenes" / f"{token}.json.gz").write_bytes(b"not gzip")
    (index.directory / "splits.json").write_text("[1, 2")
    (index.directory / "areas" / f"{made.map_name}.json").write_text(
        json.dumps({"map_name": "x", "canvas": [1, 1], "drivable": "zz", "walkable": None})
    )
    fresh = SceneProvider(str(demo_root))
    assert fresh.scene(token).to_json() == made.to_json()
    assert fresh.dataset().areas(made.map_name).drivable is not None
    assert fresh.dataset()._nusc is not None
    assert SceneIndex(demo_root, "v1.0-mini").scene(token).to_json() == made.to_json()  # written again


def test_without_the_index_nothing_is_written(demo_root, private_index):
    provider = SceneProvider(str(demo_root), use_index=False)
    provider.scene(_token(provider, demo_root))
    assert not private_index.exists()


CHECK_PROBE = """
import json, sys
from xhgp.cli import main
code = main(["cf", "check", sys.argv[1]])
print(json.dumps([code, sorted(sys.modules)]))
"""


def test_a_second_cf_check_imports_neither_torch_nor_pyg_nor_the_devkit(tmp_path):
    env = {**os.environ, "XHGP_CACHE": str(tmp_path / "cache")}
    file = "scenarios/paper/stopped_vehicle_ahead.yaml"

    def modules() -> set[str]:
        out = subprocess.run(
            [sys.executable, "-c", CHECK_PROBE, file], capture_output=True, text=True, env=env, check=True
        )
        code, loaded = json.loads(out.stdout.strip().splitlines()[-1])
        assert code == 0
        return set(loaded)

    assert "nuscenes" in modules()  # the first start fills the index through the devkit
    heavy = {"torch", "torch_geometric", "nuscenes", "matplotlib"}
    assert heavy.isdisjoint(m.split(".")[0] for m in modules())


def test_sample_timestamps_come_from_the_sample_table_without_the_devkit(demo_root, demo_nusc, tmp_path):
    from xhgp.errors import UserError

    dataset = SceneProvider().dataset(demo_root)
    samples = demo_nusc.sample[::50]
    assert [dataset.sample_timestamp(s["token"]) for s in samples] == [s["timestamp"] for s in samples]
    assert dataset._nusc is None, "the devkit's tables were not loaded"
    with pytest.raises(UserError, match="no sample 'nope'"):
        dataset.sample_timestamp("nope")
    broken = tmp_path / "town"
    shutil.copytree(demo_root, broken, symlinks=True)
    (broken / dataset.version / "sample.json").write_text("[{")
    with pytest.raises(UserError, match=r"sample\.json cannot be read as the nuScenes sample table"):
        SceneProvider().dataset(broken).sample_timestamp(samples[0]["token"])
