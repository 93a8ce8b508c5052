"""The one table of measures: every table, study, report and log names its figures from it, the study
schema's enums are its study measures, the devkit's rows are read where it says, and the old spellings are
answered with the one spelling."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import pytest
import torch

from xhgp.metrics.measures import (
    ACCURACY_METRICS,
    BY_NAME,
    FALSE_STOP_METRICS,
    MEASURES,
    STOPPING_METRICS,
    STUDY_METRICS,
    TRUTH_METRICS,
    devkit_values,
    measure,
    one_spelling,
)

ROOT = Path(__file__).resolve().parents[2]


def test_every_table_of_the_lab_names_its_figures_from_the_table():
    from dsl.study_file import METRICS
    from runner.studies.faithfulness import ADE_METRICS
    from runner.studies.report_text import SHIFT_METRICS, TABLE_METRICS
    from xhgp.metrics.false_stops import FalseStops, StoppingCalibration
    from xhgp.training.evaluate import COLUMNS, FALSE_STOP_COLUMNS, STOPPING_COLUMNS

    for names in (
        METRICS,
        ADE_METRICS,
        SHIFT_METRICS,
        TABLE_METRICS,
        COLUMNS,
        FALSE_STOP_COLUMNS,
        STOPPING_COLUMNS,
        TRUTH_METRICS,
    ):
        assert set(names) <= set(BY_NAME), names
    assert METRICS == STUDY_METRICS and COLUMNS == ACCURACY_METRICS
    assert {f.name for f in fields(FalseStops)} - {"samples"} == set(FALSE_STOP_METRICS)
    assert {f.name for f in fields(StoppingCalibration)} - {"samples"} == set(STOPPING_METRICS)
    assert "OffRoadRate" in ACCURACY_METRICS and "OffRoadRate" not in TRUTH_METRICS  # it reads no truth
    assert len({m.name for m in MEASURES}) == len(MEASURES)
    spellings = [s for m in MEASURES for s in m.old_spellings]
    assert len(spellings) == len(set(spellings)) and not set(spellings) & set(BY_NAME)


def test_the_study_schema_offers_exactly_the_study_measures():
    schema = json.loads((ROOT / "dsl" / "schema" / "study-1.schema.json").read_text())
    assert tuple(schema["properties"]["aggregates"]["items"]["enum"]) == STUDY_METRICS
    assert tuple(schema["properties"]["figure"]["properties"]["metric"]["enum"]) == STUDY_METRICS


def test_the_devkit_rows_are_read_where_the_table_says():
    rows = {"MinADEK": [1.0, 5.0, 10.0], "MinFDEK": [11.0, 15.0, 20.0], "MissRateTopK_2": [0.1, 0.5, 0.9]}
    rows["OffRoadRate"] = [0.25]
    values = devkit_values(rows, ACCURACY_METRICS)
    assert values == {
        "minADE_5": 5.0,
        "minADE_10": 10.0,
        "MissRate_5": 0.5,
        "MissRate_10": 0.9,
        "minFDE_1": 11.0,
        "OffRoadRate": 0.25,
    }


def test_validation_and_the_log_use_the_one_spelling():
    from xhgp.metrics.displacement import displacement_metrics
    from xhgp.training.train import current_log_row

    modes = torch.zeros(2, 10, 12, 2)
    found = displacement_metrics(modes, torch.full((2, 10), 0.1), torch.zeros(2, 12, 2))
    assert set(found) <= set(BY_NAME) and {"minADE_5", "MissRate_10", "minFDE_1"} <= set(found)
    old = {"epoch": 3, "val_min_ade_5": 1.2, "val_bc": 0.9, "val_miss_rate_10": 0.3, "train_min_ade": 0.5}
    assert current_log_row(old) == {
        "epoch": 3,
        "val_minADE_5": 1.2,
        "val_bc_loss": 0.9,
        "val_MissRate_10": 0.3,
        "train_min_ade": 0.5,  # a loss, not a measure
    }


def test_an_old_spelling_in_a_study_file_is_refused_with_the_one_spelling(tmp_path):
    from dsl.study_file import load_study
    from xhgp.problems import ScenarioError

    assert (
        one_spelling("min_ade_5", STUDY_METRICS) == "minADE_5"
        and one_spelling("nonsense", STUDY_METRICS) is None
    )
    with pytest.raises(KeyError, match="did you mean 'bc_loss'"):
        measure("val_bc")
    study = tmp_path / "s.yaml"
    study.write_text(
        "version: 1\nname: s\nsamples: {split: mini_val}\naggregates: [minADE_10, val_min_ade_5]\n"
        "scenarios:\n  - {name: a, scenario: {edits: [{op: lane_recall, recall: 0.5}]}}\n"
    )
    with pytest.raises(ScenarioError) as error:
        load_study(study)
    text = str(error.value)
    assert "s.yaml:4" in text and "did you mean minADE_5?" in text


def test_the_dsl_quantities_name_their_measures():
    from dsl.expectations import K_VALUES, QUANTITIES

    units = {"length": "m", "fraction": "fraction", "speed": "m/s"}
    linked = {q: spec for q, spec in QUANTITIES.items() if spec.measure}
    assert {"min_ade", "miss_rate", "min_fde", "off_road_rate", "mass_moved", "route_change"} <= set(linked)
    for q, spec in linked.items():
        for k in K_VALUES.get(q, (1,)):
            m = measure(spec.measure.format(k=k))
            assert units[spec.dimension] == m.unit, (q, m)
            assert spec.pairwise == m.compares, q
