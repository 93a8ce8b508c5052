"""`xhgp cf search STUDY_FILE`: a search on every selected sample, each pair's failures as scenario files of
its sample, a study stopped mid-way resumed with no evaluation repeated and the same table, the same table
from two worker processes, and bad input refused before anything is written."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from runner.search.run_search import SearchRequest
from runner.search.study_search import search_study
from xhgp.errors import UserError
from xhgp.problems import ScenarioError

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = ROOT / "scenarios" / "search" / "stopped-car-over-samples.yaml"
BOUNDARY = SearchRequest(boundary_axis="distance", tolerance=6.0)
SAMPLES = 3


def _study(tmp: Path, **scenario_changes) -> Path:
    doc = yaml.safe_load(SHIPPED.read_text())
    doc["samples"]["limit"] = SAMPLES
    doc["scenarios"][0]["scenario"].update(scenario_changes)
    path = tmp / "study.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _table(run) -> list[tuple]:
    return [(o.token, o.evaluations, o.failures, o.smallest_margin, o.boundary) for o in run.outcomes]


def _counting_runs(monkeypatch) -> list[Path]:
    from runner.single.run import Runner

    calls: list[Path] = []
    original = Runner.run

    def counted(self, path):
        calls.append(Path(path))
        return original(self, path)

    monkeypatch.setattr(Runner, "run", counted)
    return calls


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, demo_cache):
    tmp = tmp_path_factory.mktemp("study-search")
    study = _study(tmp)
    with pytest.MonkeyPatch.context() as m:
        calls = _counting_runs(m)
        run = search_study(study, tmp / "out", request=BOUNDARY, resimulate=False, progress=False)
    return study, run, len(calls)


def test_each_sample_is_searched_and_its_failures_name_it(uninterrupted):
    _, run, _ = uninterrupted
    assert len(run.outcomes) == SAMPLES and len({o.token for o in run.outcomes}) == SAMPLES
    out = run.written["report"].parent
    for o in run.outcomes:
        pair = yaml.safe_load((out / o.scenario / o.token / "scenario.yaml").read_text())
        assert pair["scene"]["token"] == o.token and "sweep" in pair
        assert len(o.failure_files) == o.failures
        for name in o.failure_files:
            failure = yaml.safe_load((out / name).read_text())
            assert failure["scene"]["token"] == o.token and "sweep" not in failure
        if o.boundary is not None and o.boundary[1] - o.boundary[0] <= BOUNDARY.tolerance:
            assert o.failures > 0  # a located flip has a failing side
    assert any(o.failures for o in run.outcomes), "the default drives through a close stopped car somewhere"
    report = yaml.safe_load(run.written["report"].read_text())  # JSON is YAML
    (summary,) = report["summary"]
    assert summary["samples"] == SAMPLES
    assert summary["with_failure"] == sum(o.failures > 0 for o in run.outcomes)
    assert run.written["figure"].read_bytes().startswith(b"\x89PNG")
    assert "| stopped_car |" in run.written["markdown"].read_text()


def test_a_study_stopped_mid_way_resumes_without_repeating_an_evaluation(
    uninterrupted, tmp_path, monkeypatch
):
    from runner.search import study_search

    study, first, evaluated = uninterrupted
    original = study_search.StudySearchWorker.evaluate
    done = []

    def stops_after_one(self, pair):
        if done:
            raise KeyboardInterrupt  # stopped while the second pair runs
        done.append(pair)
        return original(self, pair)

    monkeypatch.setattr(study_search.StudySearchWorker, "evaluate", stops_after_one)
    with pytest.raises(KeyboardInterrupt):
        search_study(study, tmp_path / "out", request=BOUNDARY, resimulate=False, progress=False)
    monkeypatch.setattr(study_search.StudySearchWorker, "evaluate", original)
    calls = _counting_runs(monkeypatch)
    resumed = search_study(study, tmp_path / "out", request=BOUNDARY, resimulate=False, progress=False)
    assert _table(resumed) == _table(first)
    assert done and not any(done[0][1] in str(c) for c in calls)  # the finished pair ran nothing again
    assert 0 < len(calls) < evaluated


@pytest.mark.parametrize("executor", ["local", "ray"])
def test_two_workers_give_the_same_table_locally_and_on_ray(uninterrupted, tmp_path, executor):
    if executor == "ray":
        pytest.importorskip("ray")
    study, first, _ = uninterrupted
    again = search_study(
        study,
        tmp_path / "out",
        request=BOUNDARY,
        resimulate=False,
        progress=False,
        workers=2,
        executor=executor,
    )
    assert _table(again) == _table(first)


def test_bad_input_is_refused_before_anything_is_written(tmp_path, demo_cache):
    no_space = _study(tmp_path)
    doc = yaml.safe_load(no_space.read_text())
    scenario = doc["scenarios"][0]["scenario"]
    del scenario["sweep"]
    scenario["edits"][0]["placement"]["ahead_of"]["distance"] = "20 m"
    no_space.write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(ScenarioError, match="nothing to search"):
        search_study(no_space, tmp_path / "a", request=BOUNDARY, resimulate=False, progress=False)
    with pytest.raises(UserError, match="no such expectation"):
        search_study(
            _study(tmp_path),
            tmp_path / "b",
            request=SearchRequest(objective="nope"),
            resimulate=False,
            progress=False,
        )
    with pytest.raises(UserError, match="not a sweep parameter"):
        search_study(
            _study(tmp_path), tmp_path / "c", request=SearchRequest(boundary_axis="speed"), resimulate=False
        )
    assert not any((tmp_path / name).exists() for name in "abc")


def test_each_predictors_failure_files_are_its_own_when_one_name_begins_another(tmp_path, demo_cache):
    study = _study(tmp_path)
    run = search_study(
        study,
        tmp_path / "out",
        ["xhgp-town", "xhgp-town-counterfactual"],
        BOUNDARY,
        resimulate=False,
        progress=False,
        figures=False,
    )
    for o in run.outcomes:
        assert len(o.failure_files) == o.failures
        assert all(f"-{o.predictor}-" in Path(name).name for name in o.failure_files)
    assert any(o.failures for o in run.outcomes if o.predictor == "xhgp-town")


def test_the_command_refuses_dataroot_flags_for_a_study_file(tmp_path, demo_cache):
    from tests.test_cli import _run

    out = tmp_path / "out"
    proc = _run(["cf", "search", str(SHIPPED), "--dataroot", str(tmp_path), "--out", str(out)], demo_cache)
    assert proc.returncode == 2 and "under `samples:`" in proc.stderr and not out.exists()
