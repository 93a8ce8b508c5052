"""`xhgp cf search`: margins that agree with the expectations' statuses, failures written as scenario files
that `cf run` reproduces, a boundary located by bisection, a killed search resumed to the same table, and
bad input refused before anything is written."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from runner.search.report import SCHEMA_PATH
from runner.search.run_search import SearchRequest, search_file
from runner.search.search import SearchFile
from tests.test_cli import _run

ROOT = Path(__file__).resolve().parents[3]
STOPPED = ROOT / "scenarios" / "search" / "stopped-car-distance.yaml"
FIND = SearchRequest(budget=6, batch=3, seed=0)


def _table(run) -> list[tuple]:
    return [(e.params["distance"], e.margin, e.deciding) for o in run.outcomes for e in o.evaluations]


@pytest.fixture(scope="module")
def found(tmp_path_factory, demo_cache):
    out = tmp_path_factory.mktemp("search") / "out"
    return search_file(STOPPED, out, request=FIND, progress=False)


def test_margins_agree_with_the_statuses_and_the_report_has_its_schema(found):
    evaluations = found.outcomes[0].evaluations
    assert len(evaluations) == FIND.budget
    for e in evaluations:
        for name, status in e.statuses.items():
            m = e.margins[name]
            assert (m is not None and (m < 0) == (status == "failed")) or m == 0, (e.params, name, m, status)
    report = json.loads(found.written["report"].read_text())
    jsonschema.validate(report, json.loads(SCHEMA_PATH.read_text()))
    assert report["space"] == [
        {"name": "distance", "kind": "float", "low": 8.0, "high": 60.0, "step": None, "choices": []}
    ]
    assert "| distance | margin | status |" in found.written["markdown"].read_text()
    assert found.written["figure"].read_bytes().startswith(b"\x89PNG")


def test_each_failure_is_a_scenario_file_that_cf_run_reproduces(found, tmp_path, demo_cache):
    failures = found.outcomes[0].failures
    assert failures, "the default drives through a car stopped close ahead on this sample"
    files = sorted((found.written["report"].parent / "failures").glob("*.yaml"))
    assert len(files) == len(failures)
    first = failures[0]
    proc = _run(["cf", "run", str(files[0]), "--out", str(tmp_path / "run"), "--format", "json"], demo_cache)
    assert proc.returncode == 1, proc.stderr  # the expectation fails again
    variant = json.loads(proc.stdout)["variants"][0]
    assert variant["id"] == first.variant and variant["params"]["distance"] == first.params["distance"]
    result = next(r for r in variant["expectations"] if r["name"] == first.deciding)
    assert result["status"] == "failed"


def test_a_search_killed_after_its_first_batch_resumes_to_the_same_table(
    found, tmp_path, monkeypatch, demo_cache
):
    import runner.search.search as search_module

    original = search_module._run_rows
    calls = []

    def dies_on_the_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt  # the process dies mid-search: the first batch is in the store
        return original(*args, **kwargs)

    monkeypatch.setattr(search_module, "_run_rows", dies_on_the_second)
    with pytest.raises(KeyboardInterrupt):
        search_file(STOPPED, tmp_path / "out", request=FIND, progress=False)
    monkeypatch.setattr(search_module, "_run_rows", original)
    resumed = search_file(STOPPED, tmp_path / "out", request=FIND, progress=False)
    assert _table(resumed) == _table(found)


def test_the_boundary_is_located_to_the_tolerance_by_bisection(tmp_path, demo_cache):
    done = search_file(
        STOPPED,
        tmp_path / "out",
        request=SearchRequest(boundary_axis="distance", tolerance=1.0),
        progress=False,
    )
    outcome = done.outcomes[0]
    low, high = outcome.boundary
    assert 0 < high - low <= 1.0 and len(outcome.evaluations) <= 16
    at = {e.params["distance"]: e for e in outcome.evaluations}
    assert at[low].failed != at[high].failed  # the outcome differs at the interval's two ends


def test_bad_input_is_one_located_error_and_nothing_is_written(tmp_path, demo_cache):
    no_sweep = tmp_path / "no-sweep.yaml"
    no_sweep.write_text(
        STOPPED.read_text().replace(
            "sweep:\n  distance: {uniform: {low: 8, high: 60}, samples: 1}\n", "params: {distance: 20}\n"
        )
    )
    out = tmp_path / "out"
    proc = _run(["cf", "search", str(no_sweep), "--out", str(out)], demo_cache)
    assert (
        proc.returncode == 2 and "no-sweep.yaml:6:1:" in proc.stderr and "no sweep parameter" in proc.stderr
    )
    proc = _run(["cf", "search", str(STOPPED), "--objective", "stays calm", "--out", str(out)], demo_cache)
    assert (
        proc.returncode == 2 and "has no such expectation" in proc.stderr and "no likely mode" in proc.stderr
    )
    proc = _run(["cf", "search", str(STOPPED), "--budget", "0", "--out", str(out)], demo_cache)
    assert proc.returncode == 2 and "expected a number >= 1" in proc.stderr
    proc = _run(["cf", "search", str(STOPPED), "--boundary", "speed", "--out", str(out)], demo_cache)
    assert proc.returncode == 2 and "not a sweep parameter" in proc.stderr
    no_expectation = tmp_path / "no-expect.yaml"
    no_expectation.write_text(STOPPED.read_text().split("expect:")[0])
    proc = _run(["cf", "search", str(no_expectation), "--out", str(out)], demo_cache)
    assert proc.returncode == 2 and "no expectation" in proc.stderr
    assert not out.exists()


def test_the_space_of_each_kind_of_axis(tmp_path):
    from runner.search.space import search_space
    from xhgp.yaml_source import Source

    data = {
        "sweep": {
            "a": {"range": {"start": 0, "stop": 1, "step": 0.25}},
            "b": {"normal": {"mean": 10, "std": 2}, "samples": 3},
            "c": ["left", "right"],
        }
    }
    a, b, c = search_space(Source("f.yaml", data, {}))
    assert (a.kind, a.low, a.high, a.step) == ("float", 0.0, 1.0, 0.25) and a.grid(99) == [
        0,
        0.25,
        0.5,
        0.75,
        1.0,
    ]
    assert (b.low, b.high) == (4.0, 16.0) and b.middle() == 10.0
    assert c.kind == "choice" and c.grid(5) == ["left", "right"] and c.middle() == "left"
    assert isinstance(SearchFile, type)


def test_the_grid_spreads_its_points_and_a_grid_search_runs_them_first(tmp_path, demo_cache):
    from runner.search.search import grid_points
    from runner.search.space import Axis

    assert [p["t"] for p in grid_points([Axis("t", "float", 1, 5, 0.5)], 24)] == [
        1 + 0.5 * k for k in range(9)
    ]
    two = grid_points([Axis("a", "float", 0, 1), Axis("b", "choice", choices=("x", "y"))], 9)
    assert len(two) == 6 and {p["b"] for p in two} == {"x", "y"}
    done = search_file(
        STOPPED, tmp_path / "out", request=SearchRequest(budget=4, sampler="grid"), progress=False
    )
    assert [e.params["distance"] for e in done.outcomes[0].evaluations] == [
        8.0,
        8 + 52 / 3,
        8 + 104 / 3,
        60.0,
    ]


def test_the_command_exits_1_when_it_finds_failures_and_names_the_smallest(tmp_path, demo_cache):
    out = tmp_path / "out"
    proc = _run(
        ["cf", "search", str(STOPPED), "--sampler", "grid", "--budget", "2", "--out", str(out), "--quiet"],
        demo_cache,
    )
    assert proc.returncode == 1, proc.stderr  # distance 8 m: a likely mode drives through the car
    assert (
        "1 of 2 evaluations fail; smallest margin -0.5 (no likely mode drives through the stopped car)"
        in (proc.stdout)
    )
    assert (out / "report.json").is_file() and len(list((out / "failures").glob("*.yaml"))) == 1


def test_a_search_block_gives_bounds_without_a_sweep_and_cf_run_uses_the_default(tmp_path, demo_cache):
    text = STOPPED.read_text().replace(
        "sweep:\n  distance: {uniform: {low: 8, high: 60}, samples: 1}\n",
        "params: {distance: 30}\nsearch:\n  distance: {uniform: {low: 8, high: 60}, samples: 1}\n",
    )
    path = tmp_path / "block.yaml"
    path.write_text(text)
    proc = _run(["cf", "check", str(path)], demo_cache)
    assert proc.returncode == 0 and "1 variant(s)" in proc.stdout, proc.stderr  # cf run: the default, 30 m
    done = search_file(
        path, tmp_path / "out", request=SearchRequest(budget=2, sampler="grid"), progress=False
    )
    assert [e.params["distance"] for e in done.outcomes[0].evaluations] == [8.0, 60.0]
    assert done.outcomes[0].evaluations[0].failed and "search:" not in done.written["markdown"].read_text()
    [failure] = (tmp_path / "out" / "failures").glob("*.yaml")
    assert "search:" not in failure.read_text() and "distance: 8.0" in failure.read_text()


def test_a_faithfulness_error_is_an_objective_through_the_re_simulated_future(tmp_path, demo_cache):
    doc = yaml.safe_load(STOPPED.read_text())
    doc["expect"] = [
        {
            "name": "the modes stay near the re-simulated future",
            "quantity": "simulated_min_ade",
            "k": 5,
            "at_most": "2 m",
        }
    ]
    path = tmp_path / "faithful.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    run = search_file(
        path, tmp_path / "out", request=SearchRequest(budget=2, batch=2, seed=0), progress=False
    )
    evaluations = run.outcomes[0].evaluations
    assert len(evaluations) == 2 and all(e.margin is not None for e in evaluations)
    assert {e.deciding for e in evaluations} == {"the modes stay near the re-simulated future"}
