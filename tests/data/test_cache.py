"""The Scene cache: keyed by what made it, resumable, self-repairing, and fast to load for training."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import pytest
import torch

from xhgp.data.cache import extract_split, split_directory
from xhgp.data.nuscenes import DEFAULT_SETTINGS, SceneExtractor
from xhgp.errors import UserError
from xhgp.graph import build_heterograph
from xhgp.packed_graphs import PackedSplit, extract_and_pack, load_split

LIMIT = 24


@pytest.fixture()
def extracted(demo_nusc, tmp_path):
    result = extract_and_pack(demo_nusc, "mini_val", tmp_path, workers=2, progress=False, limit=LIMIT)
    return result


def test_extract_writes_entries_and_a_packed_split(extracted, demo_nusc, tmp_path):
    assert extracted.tokens == LIMIT and extracted.extracted == LIMIT and not extracted.failed
    entries = sorted((extracted.directory / "entries").glob("*.json.gz"))
    assert len(entries) == LIMIT
    manifest = json.loads((extracted.directory / "manifest.json").read_text())
    assert manifest["split"] == f"mini_val[:{LIMIT}]" and len(manifest["tokens"]) == LIMIT

    split = load_split(demo_nusc, "mini_val", tmp_path, limit=LIMIT)
    assert len(split) == LIMIT
    extractor = SceneExtractor(demo_nusc)
    for i in (0, LIMIT // 2, LIMIT - 1):
        direct = build_heterograph(extractor.scene(split.tokens[i]))
        cached = split[i]
        assert cached.token == direct.token
        for store in direct.node_stores + direct.edge_stores:
            for attr, value in store.items():
                assert torch.equal(cached[store._key][attr], value), (store._key, attr)
        assert torch.equal(cached.y, direct.y)


def test_the_data_layer_writes_scene_entries_and_no_graphs(demo_nusc, tmp_path):
    """Evaluation reads Scenes only: extracting entries builds no graph and writes no packed file; packing
    them afterwards reuses every entry."""
    entries_only = extract_split(demo_nusc, "mini_val", tmp_path, progress=False, limit=8)
    assert entries_only.extracted == 8 and not (entries_only.directory / "packed.pt").exists()
    packed = extract_and_pack(demo_nusc, "mini_val", tmp_path, progress=False, limit=8)
    assert packed.extracted == 0 and packed.reused == 8 and len(PackedSplit(packed.directory)) == 8


def test_a_changed_setting_never_reuses_the_cache(extracted, demo_nusc, tmp_path):
    other = replace(DEFAULT_SETTINGS, proximal_distance_m=3.0)
    again = extract_and_pack(demo_nusc, "mini_val", tmp_path, other, progress=False, limit=LIMIT)
    assert again.directory != extracted.directory
    assert again.extracted == LIMIT and again.reused == 0
    same = extract_and_pack(demo_nusc, "mini_val", tmp_path, DEFAULT_SETTINGS, progress=False, limit=LIMIT)
    assert same.directory == extracted.directory and same.reused == LIMIT and same.extracted == 0


def test_an_interrupted_run_resumes(extracted, demo_nusc, tmp_path):
    entries = sorted((extracted.directory / "entries").glob("*.json.gz"))
    for path in entries[:5]:
        path.unlink()
    (extracted.directory / "packed.pt").unlink()
    again = extract_and_pack(demo_nusc, "mini_val", tmp_path, progress=False, limit=LIMIT)
    assert again.extracted == 5 and again.reused == LIMIT - 5
    assert len(load_split(demo_nusc, "mini_val", tmp_path, limit=LIMIT)) == LIMIT


def test_a_corrupt_entry_is_reported_and_extracted_again(extracted, demo_nusc, tmp_path):
    victim = sorted((extracted.directory / "entries").glob("*.json.gz"))[3]
    good = victim.read_bytes()
    victim.write_bytes(good[: len(good) // 2])  # a truncated write
    (extracted.directory / "packed.pt").unlink()
    again = extract_and_pack(demo_nusc, "mini_val", tmp_path, progress=False, limit=LIMIT)
    assert again.corrupt == 1 and not again.failed
    assert victim.read_bytes() == good


def test_a_corrupt_packed_file_is_a_clear_error_and_rebuilt(extracted, demo_nusc, tmp_path):
    (extracted.directory / "packed.pt").write_bytes(b"not a torch file")
    with pytest.raises(UserError, match="unreadable"):
        PackedSplit(extracted.directory)
    extract_and_pack(demo_nusc, "mini_val", tmp_path, progress=False, limit=LIMIT)
    assert len(PackedSplit(extracted.directory)) == LIMIT


def test_unknown_split_and_missing_cache_are_clear_errors(demo_nusc, tmp_path):
    with pytest.raises(UserError, match="unknown split"):
        extract_and_pack(demo_nusc, "test", tmp_path, progress=False)
    with pytest.raises(UserError, match="run `xhgp extract`"):
        load_split(demo_nusc, "mini_train", tmp_path)


def test_a_limited_split_reuses_the_whole_splits_entries(extracted, demo_nusc, tmp_path):
    whole = split_directory(demo_nusc, "mini_val", DEFAULT_SETTINGS, tmp_path)[0] / "entries"
    whole.mkdir(parents=True)
    for entry in (extracted.directory / "entries").glob("*.json.gz"):
        shutil.copyfile(entry, whole / entry.name)

    fewer = extract_and_pack(demo_nusc, "mini_val", tmp_path, progress=False, limit=LIMIT // 2)
    assert fewer.directory != extracted.directory
    assert fewer.extracted == 0 and fewer.reused == LIMIT // 2
    assert (
        load_split(demo_nusc, "mini_val", tmp_path, limit=LIMIT // 2).tokens
        == extracted_tokens(extracted)[: LIMIT // 2]
    )


def extracted_tokens(result) -> list[str]:
    return json.loads((result.directory / "manifest.json").read_text())["tokens"]


def test_a_truncated_entry_behind_an_intact_packed_file_is_extracted_again(extracted, demo_nusc, tmp_path):
    from xhgp.data.cache import load_scenes

    victim = sorted((extracted.directory / "entries").glob("*.json.gz"))[3]
    good = victim.read_bytes()
    victim.write_bytes(good[: len(good) // 2])
    again = extract_and_pack(demo_nusc, "mini_val", tmp_path, progress=False, limit=LIMIT)
    assert again.corrupt == 1 and again.extracted == 1 and not again.failed
    assert victim.read_bytes() == good  # the same bytes as the first extraction
    victim.write_bytes(b"\x1f\x8b garbage of the right size..."[: len(good)].ljust(len(good), b"x"))
    scenes = load_scenes(
        demo_nusc, "mini_val", tmp_path, limit=LIMIT, progress=False
    )  # same size: read fails
    assert len(scenes) == LIMIT and victim.read_bytes() == good


def test_two_concurrent_extractions_of_one_split_both_succeed(demo_root, tmp_path):
    import subprocess
    import sys

    code = (
        "import sys; from xhgp.data.dataset import open_nuscenes; from xhgp.packed_graphs import extract_and_pack; "
        f"r = extract_and_pack(open_nuscenes({str(demo_root)!r}), 'mini_val', {str(tmp_path)!r}, workers=1, "
        "progress=False, limit=40); print(r.extracted, r.reused, len(r.failed))"
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-500:] for o in outs]
    counts = sorted(tuple(map(int, o[0].split())) for o in outs)
    assert counts == [(0, 40, 0), (40, 0, 0)]  # the second waited for the first, then reused everything


def test_packed_graphs_carry_the_other_agents_recorded_futures(extracted, demo_nusc, tmp_path):
    import numpy as np
    from nuscenes.prediction import PredictHelper

    from xhgp.graph import graph_agents

    split = load_split(demo_nusc, "mini_val", tmp_path, limit=LIMIT)
    extractor, helper = SceneExtractor(demo_nusc), PredictHelper(demo_nusc)
    checked = 0
    for i in range(0, LIMIT, 4):
        scene, graph = extractor.scene(split.tokens[i]), split[i]
        for node_type, agents in graph_agents(scene).items():
            for row, agent in enumerate(agents):
                future = graph[node_type].future[row].numpy()
                if agent is scene.focal:
                    assert np.isnan(future).all()  # the focal agent's future is the label, y
                    continue
                recorded = helper.get_future_for_agent(
                    agent.instance_token, scene.sample_token, 6, in_agent_frame=False
                )
                n = len(recorded)
                np.testing.assert_allclose(future[:n], scene.to_local(recorded), atol=1e-3)
                assert np.isnan(future[n:]).all()  # the agent left the recording
                checked += 1
    assert checked > 10


def test_packing_in_workers_gives_the_one_process_packed_file(demo_nusc, tmp_path):
    """Graphs built by forked workers (after this process ran multi-threaded torch ops, which a fork must
    survive) are packed in split order, tensor for tensor as one process packs them."""
    torch.arange(1 << 20, dtype=torch.float32).sin().sum()  # an OpenMP region in the parent before forking
    one = extract_and_pack(demo_nusc, "mini_val", tmp_path / "one", workers=1, progress=False, limit=LIMIT)
    two = extract_and_pack(demo_nusc, "mini_val", tmp_path / "two", workers=2, progress=False, limit=LIMIT)
    a = torch.load(one.directory / "packed.pt", weights_only=True)
    b = torch.load(two.directory / "packed.pt", weights_only=True)
    assert a["tokens"] == b["tokens"] and a["dims"] == b["dims"] and a["data"].keys() == b["data"].keys()
    assert any(name.endswith("/future_heading") for name in a["data"])
    for name in a["data"]:
        assert torch.equal(a["counts"][name], b["counts"][name]), name
        assert torch.equal(a["data"][name].nan_to_num(-99), b["data"][name].nan_to_num(-99)), name


def test_graphs_packed_from_the_scenes_just_extracted_are_those_of_the_entries_read_back(demo_nusc, tmp_path):
    """A first run packs the graphs its extraction built from each Scene in memory; packing again after the
    packed file is gone reads every entry back: the same file, tensor for tensor."""
    first = extract_and_pack(demo_nusc, "mini_val", tmp_path, workers=2, progress=False, limit=LIMIT)
    assert first.extracted == LIMIT and first.derived == {}  # what was derived is packed, not returned
    fresh = torch.load(first.directory / "packed.pt", weights_only=True)
    (first.directory / "packed.pt").unlink()
    again = extract_and_pack(demo_nusc, "mini_val", tmp_path, workers=1, progress=False, limit=LIMIT)
    assert again.extracted == 0 and again.reused == LIMIT
    read_back = torch.load(again.directory / "packed.pt", weights_only=True)
    assert fresh["tokens"] == read_back["tokens"] and fresh["entry_bytes"] == read_back["entry_bytes"]
    for name in fresh["data"]:
        assert torch.equal(fresh["counts"][name], read_back["counts"][name]), name
        assert torch.equal(fresh["data"][name].nan_to_num(-99), read_back["data"][name].nan_to_num(-99)), name


def test_graphs_packed_before_they_carried_attributes_are_refused_by_name_and_packed_again(
    extracted, demo_nusc, tmp_path
):
    path = extracted.directory / "packed.pt"
    packed = torch.load(path, weights_only=True)
    packed["format"] = 1  # what this xhgp wrote before agent nodes carried their attribute
    torch.save(packed, path)
    with pytest.raises(UserError, match=r"of format 1, this xhgp reads 2 .*`xhgp cf training-data`"):
        PackedSplit(extracted.directory)
    extract_and_pack(demo_nusc, "mini_val", tmp_path, progress=False, limit=LIMIT)
    graph = PackedSplit(extracted.directory)[0]
    assert graph["vehicle"].attribute.dtype == torch.long and (graph["vehicle"].attribute > 0).any()
