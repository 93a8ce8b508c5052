"""Sweeps, extends, the shipped scenario files, the CLI, and a property-based fuzz test of the compiler."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from dsl.compiler import SceneProvider, compile_file
from dsl.compose import load_document
from dsl.study_file import is_study_file
from dsl.sweeps import expand
from xhgp.problems import ScenarioError
from xhgp.yaml_source import parse_yaml

SCENARIOS = sorted(
    p
    for p in (Path(__file__).resolve().parents[2] / "scenarios").rglob("*.yaml")
    if not is_study_file(p)  # studies/ and training/ hold study files (tested in test_study)
)
TOKEN = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"


def _variants(text: str):
    return expand(parse_yaml(text, "s.yaml"))


def test_list_sweep_gives_stable_distinct_ids():
    text = "version: 1\nname: s\nsweep: {recall: [0.9, 0.5, 0.0]}\nedits:\n  - {op: lane_recall, recall: '${recall}'}\n"
    a, b = _variants(text), _variants(text)
    assert [v.id for v in a] == [v.id for v in b] and len({v.id for v in a}) == 3
    assert [v.label for v in a] == ["recall=0.9", "recall=0.5", "recall=0"]
    assert a[1].source.data["edits"][0]["recall"] == 0.5  # substituted with its type


def test_grid_zip_range_and_seeded_draws():
    grid = _variants("version: 1\nsweep: {a: [1, 2], b: {range: {start: 0, stop: 1, step: 0.5}}}\n")
    assert [v.params for v in grid] == [
        {"a": 1, "b": 0.0},
        {"a": 1, "b": 0.5},
        {"a": 1, "b": 1.0},
        {"a": 2, "b": 0.0},
        {"a": 2, "b": 0.5},
        {"a": 2, "b": 1.0},
    ]
    zipped = _variants("version: 1\nsweep_mode: zip\nsweep: {a: [1, 2], b: [3, 4]}\n")
    assert [v.params for v in zipped] == [{"a": 1, "b": 3}, {"a": 2, "b": 4}]
    draws = "version: 1\nseed: 4\nsweep: {s: {uniform: {low: 0, high: 1}, samples: 5}}\n"
    assert [v.params for v in _variants(draws)] == [v.params for v in _variants(draws)]
    other = [v.params for v in _variants(draws.replace("seed: 4", "seed: 5"))]
    assert other != [v.params for v in _variants(draws)]
    normal = _variants("version: 1\nsweep: {s: {normal: {mean: 1, std: 0.1}, samples: 3}}\n")
    assert len(normal) == 3 and all(0.5 < v.params["s"] < 1.5 for v in normal)


def test_an_exploding_sweep_is_refused_before_it_is_expanded():
    with pytest.raises(ScenarioError, match=r"makes 1e\+09 variants"):
        _variants("version: 1\nsweep: {a: {range: {start: 0, stop: 1, step: 1.0e-9}}}\n")
    with pytest.raises(ScenarioError, match="at most 2000"):
        _variants("version: 1\nsweep: {a: {uniform: {low: 0, high: 1}, samples: 1000000000}}\n")


def test_unknown_parameter_and_bad_substitution_are_reported():
    with pytest.raises(ScenarioError) as exc:
        _variants("version: 1\nsweep: {recall: [0.5]}\nedits:\n  - {op: lane_recall, recall: '${recal}'}\n")
    assert "unknown parameter ${recal}" in str(exc.value) and "did you mean recall?" in str(exc.value)
    with pytest.raises(ScenarioError) as exc:  # valid before expansion, not after
        _variants("version: 1\nsweep: {n: [oops]}\nedits:\n  - {op: drop_lanes, on_focal_path: '${n}'}\n")
    assert "variant n=oops" in str(exc.value)


def test_extends_merges_and_appends_edits(tmp_path):
    (tmp_path / "base.yaml").write_text(
        f"version: 1\nscene: {{token: {TOKEN}}}\nseed: 3\nedits:\n  - {{op: lane_recall, recall: 0.9}}\n"
    )
    (tmp_path / "child.yaml").write_text(
        "version: 1\nextends: base.yaml\nseed: 8\nedits:\n  - {op: drop_edges, relation: p2v}\n"
    )
    doc = load_document(tmp_path / "child.yaml")
    assert doc.data["seed"] == 8 and doc.data["scene"]["token"] == TOKEN
    assert [e["op"] for e in doc.data["edits"]] == ["lane_recall", "drop_edges"]
    assert doc.where(("edits", 0))[0].endswith("base.yaml") and doc.where(("edits", 1))[0].endswith(
        "child.yaml"
    )
    (tmp_path / "loop.yaml").write_text("version: 1\nextends: loop.yaml\n")
    with pytest.raises(ScenarioError, match="cycle"):
        load_document(tmp_path / "loop.yaml")


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: str(p.relative_to(p.parents[1])))
def test_every_shipped_scenario_compiles(path, provider):
    compiled = compile_file(path, provider)
    assert compiled
    for c in compiled:
        assert c.graph["vehicle"].num_nodes >= 1
        c.graph.validate()


def test_a_compiled_scenario_is_deterministic(provider):
    path = next(p for p in SCENARIOS if p.name == "lane_recall_sweep.yaml")
    a = [c.scene.to_json() for c in compile_file(path, provider)]
    b = [c.scene.to_json() for c in compile_file(path, SceneProvider())]
    assert a == b and len(set(a)) == len(a)


def test_binding_errors_name_candidates(tmp_path, provider):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        f"version: 1\nscene: {{token: {TOKEN[:-1]}0}}\nedits:\n  - op: remove_agents\n    agents: {{token: zzz}}\n"
    )
    with pytest.raises(ScenarioError) as exc:
        compile_file(bad, provider)
    assert "bad.yaml:2:" in str(exc.value) and "no such prediction token" in str(exc.value)
    assert TOKEN in str(exc.value)  # the nearest real token is suggested
    bad.write_text(
        f"version: 1\nscene: {{token: {TOKEN}}}\nedits:\n  - op: remove_agents\n    agents: {{token: zzz}}\n"
    )
    with pytest.raises(ScenarioError) as exc:
        compile_file(bad, provider)
    assert "bad.yaml:5:" in str(exc.value) and "candidates:" in str(exc.value)


def test_cf_check_cli_reports_every_problem_and_exits_2(tmp_path, demo_cache):
    from tests.test_cli import _run

    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nsed: 1\nedits:\n  - op: remove_agent\n")
    proc = _run(["cf", "check", str(bad)], demo_cache)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert (
        f"{bad}:2:1" in proc.stderr
        and "did you mean seed?" in proc.stderr
        and "did you mean remove_agents?" in proc.stderr
    )
    good = next(p for p in SCENARIOS if p.name == "lane_recall_sweep.yaml")
    proc = _run(["cf", "expand", str(good)], demo_cache)
    assert proc.returncode == 0 and len(yaml.safe_load(proc.stdout)) == 6


def test_a_sweep_over_samples_and_lane_nodes_is_typed_after_substitution(tmp_path, provider):
    other = "ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5"
    path = tmp_path / "s.yaml"
    path.write_text(
        f"version: 1\nname: s\nsweep_mode: zip\nsweep: {{tok: [{TOKEN}, {other}], node: [3, 5]}}\n"
        "scene: {token: '${tok}'}\nchecks: {focal_without_lane: ignore}\n"
        "edits:\n  - {op: drop_lanes, ids: ['${node}']}\n"
    )
    compiled = compile_file(path, provider)
    assert [c.base.token for c in compiled] == [TOKEN, other]
    assert [len(c.base.lanes) - len(c.scene.lanes) for c in compiled] == [1, 1]
    path.write_text(path.read_text().replace("node: [3, 5]", "node: [3, x]"))
    with pytest.raises(ScenarioError) as exc:  # the wrong type is reported for its variant
        compile_file(path, provider)
    assert "edits[0].ids[0]: wrong type" in str(exc.value) and "variant" in str(exc.value)


def test_yaml_syntax_errors_read_naturally():
    with pytest.raises(ScenarioError) as exc:
        parse_yaml("a: [1, 2\nb: 3\n", "s.yaml")
    text = str(exc.value)
    assert "s.yaml:2:" in text and "check the indentation and quoting near this line" in text
    assert "did you mean" not in text


def test_the_compiler_checks_each_scene_against_its_own_map(tmp_path, provider, monkeypatch):
    from dataclasses import replace

    from xhgp.data.provider import Dataset

    asked = []
    original_scene, original_areas = Dataset.scene, Dataset.areas

    def scene_on_another_map(self, token):
        return replace(original_scene(self, token), map_name="boston-seaport")

    def areas(self, map_name):
        asked.append(map_name)
        return original_areas(self, "singapore-onenorth")

    monkeypatch.setattr(Dataset, "scene", scene_on_another_map)
    monkeypatch.setattr(Dataset, "areas", areas)
    path = tmp_path / "s.yaml"
    path.write_text(f"version: 1\nname: s\nscene: {{token: {TOKEN}}}\nedits: []\n")
    compile_file(path, SceneProvider())
    assert asked == ["boston-seaport"]  # not the dataset's first log's map
