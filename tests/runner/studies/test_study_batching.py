"""A study predicts blocks of samples together and each distinct graph once: the rows are those of one
sample at a time with every input predicted, field for field, and a predictor that cannot predict one
sample of a block loses only that sample."""

from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np

import runner.studies.study as study_module
from runner.studies.store import ResultRow
from runner.studies.study import run_study
from tests.runner.studies.test_study import small_study
from xhgp.inference.predictor import XHGPPredictor
from xhgp.inference.predictor_spec import load_predictor

SAME_ROW = [f for f in ResultRow.__dataclass_fields__ if f != "seconds"]


def _rows(result) -> dict:
    return {(r.sample, r.variant): tuple(asdict(r)[f] for f in SAME_ROW) for r in result.rows}


def test_blocks_of_samples_and_shared_graphs_give_the_rows_of_one_sample_at_a_time(
    tmp_path, demo_cache, monkeypatch
):
    study = small_study(tmp_path, limit=5, every=20, name="blocks", recalls="1.0, 0.9, 0.0")
    blocks = run_study(study, tmp_path / "blocks", progress=False)

    monkeypatch.setattr(study_module, "SAMPLES_PER_ITEM", 1)
    plain_predict = XHGPPredictor.predict

    def every_input(self, inputs, seed):  # no sharing: each input predicted on its own graph
        from xhgp.inference.predict import predict_samples

        return predict_samples(self.model, list(inputs), seed, self.samples, self.batch_size)

    monkeypatch.setattr(XHGPPredictor, "predict", every_input)
    one_by_one = run_study(study, tmp_path / "one", progress=False)
    monkeypatch.setattr(XHGPPredictor, "predict", plain_predict)
    assert _rows(blocks) == _rows(one_by_one) and len(blocks.rows) == 5 * 5


def test_inputs_with_one_graph_share_one_prediction_with_the_numbers_of_each(demo_scenes):
    from xhgp.inference import InferenceInput

    predictor = load_predictor("xhgp-town").inner
    scene = demo_scenes[0]
    inputs = [
        InferenceInput(scene),
        InferenceInput(replace(scene, provenance=("an edit that changed nothing",))),
    ]
    inputs.append(InferenceInput(scene, seed=5))  # another seed: predicted anew
    shared = predictor.predict(inputs, 0)
    assert shared[0] is shared[1] and shared[2] is not shared[0]
    alone = predictor.predict([inputs[1]], 0)[0]
    np.testing.assert_array_equal(alone.modes, shared[1].modes)
    assert alone.traversals == shared[1].traversals


FAILING_TOKEN: list[str] = []  # set by the test: the one sample the predictor below refuses


class FailsOnOneSample:
    """The devkit's constant velocity, except on the sample in FAILING_TOKEN."""

    name = "fails-on-one"
    identity = "test predictor, fails on one sample"
    capabilities = frozenset()

    def predict(self, inputs, seed):
        from xhgp.inference.physics import PhysicsPredictor

        if any(i.scene.token in FAILING_TOKEN for i in inputs):
            raise RuntimeError("this sample is refused")
        return PhysicsPredictor("cv").predict(inputs, seed)


def test_a_sample_that_cannot_be_predicted_loses_only_itself_in_its_block(tmp_path, demo_cache, monkeypatch):
    study = small_study(tmp_path, limit=4, every=20, name="one-fails")
    spec = "tests.runner.studies.test_study_batching:FailsOnOneSample"
    first = run_study(study, tmp_path / "first", progress=False, predictors=[spec])
    victim = first.tokens[1]
    FAILING_TOKEN.append(victim)
    try:
        result = run_study(study, tmp_path / "second", progress=False, predictors=[spec])
    finally:
        FAILING_TOKEN.clear()
    before = {(r.sample, r.variant): r.status for r in first.rows}
    for r in result.rows:
        if r.sample == victim:
            assert r.status == "failed" and "cannot be predicted" in r.error
        else:  # the others of its block as they were (a variant that does not compile stays failed)
            assert r.status == before[(r.sample, r.variant)]
    assert sum(r.status == "ok" for r in result.rows if r.sample != victim) > 0


def test_the_sharing_window_changes_no_number(demo_scenes, monkeypatch):
    import xhgp.inference.predictor as predictor_module
    from xhgp.inference import InferenceInput

    predictor = load_predictor("xhgp-town").inner
    inputs = [InferenceInput(s) for s in demo_scenes[:3] for _ in range(2)]
    whole = predictor.predict(inputs, 0)
    monkeypatch.setattr(predictor_module, "SHARING_WINDOW", 3)  # a window ends between a sample's two copies
    windowed = predictor.predict(inputs, 0)
    for a, b in zip(whole, windowed, strict=True):
        np.testing.assert_array_equal(a.modes, b.modes)
        assert a.traversals == b.traversals
    assert (
        whole[0] is whole[1] and windowed[2] is not windowed[3]
    )  # copies apart in two windows: predicted twice


def test_the_progress_bar_counts_samples_from_those_already_done_to_the_total(
    tmp_path, demo_cache, monkeypatch
):
    study = small_study(tmp_path, limit=6, every=20, name="bar", recalls="1.0, 0.0")
    seen = []

    class Recorded(study_module.tqdm):
        def close(self):
            if not getattr(self, "recorded", False):  # tqdm closes again when it is collected
                self.recorded = True
                seen.append((self.total, self.n))
            super().close()

        def __init__(self, *args, **kwargs):
            seen.append(("initial", kwargs.get("initial", 0)))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(study_module, "tqdm", Recorded)
    run_study(study, tmp_path / "bar", progress=True)  # 6 samples in two blocks of SAMPLES_PER_ITEM
    run_study(study, tmp_path / "bar", progress=True)  # resumed: every sample already in the store
    assert seen == [("initial", 0), (6, 6), ("initial", 6), (6, 6)]
