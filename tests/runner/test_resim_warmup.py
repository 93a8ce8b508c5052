"""Re-simulation started before the model loads (runner.resim_warmup): which files start a replay and where
it stops, and that a run on a warmed re-simulator gives the ground truth a cold one gives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dsl.compiler import SceneProvider
from runner.resim_warmup import first_replay_steps, warm_resimulators
from runner.single.run import Runner
from xhgp.resim.resimulate import sample_step

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
STOPPED_CAR = SCENARIOS / "paper" / "stopped_vehicle_ahead.yaml"
LANES_ONLY = SCENARIOS / "paper" / "drop_lanes_on_gt_path.yaml"


def test_only_files_with_world_edits_start_a_replay_at_their_sample(demo_nusc, tmp_path):
    provider = SceneProvider()
    broken = tmp_path / "broken.yaml"
    broken.write_text("version: 1\nscene: {token: [\n")
    steps = first_replay_steps([broken, LANES_ONLY, STOPPED_CAR], provider)
    (root,) = steps
    token = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"  # the file's sample
    assert Path(root).resolve() == Path(demo_nusc.dataroot).resolve()
    assert steps[root] == sample_step(demo_nusc, token.split("_")[1])
    assert first_replay_steps([broken, LANES_ONLY], provider) == {}  # nothing to re-simulate, nothing raised


def test_a_run_on_a_warmed_resimulator_gives_the_cold_runs_ground_truth(shipped_runner):
    provider = shipped_runner.provider
    warm = warm_resimulators([STOPPED_CAR], provider)
    warmed = Runner(shipped_runner.predictors, provider=provider, resimulators=warm, noise_seeds=0)
    cold = Runner(shipped_runner.predictors, provider=provider, noise_seeds=0)
    try:
        hot_truth = warmed.run(STOPPED_CAR).variants[0].ground_truth.truth
        (root,) = warm
        assert warmed.resimulators[root] is warm[root]  # the run used the replaying worker
        cold_truth = cold.run(STOPPED_CAR).variants[0].ground_truth.truth
    finally:
        warmed.close()
        cold.close()
    assert hot_truth.source == cold_truth.source == "simulated"
    np.testing.assert_array_equal(hot_truth.future, cold_truth.future)


def test_cf_run_hands_the_warmed_resimulators_to_its_runner(monkeypatch, tmp_path):
    import runner.resim_warmup as warmup
    import runner.single.run as run_module
    from xhgp.cli import build_parser
    from xhgp.cli.cf import cmd_cf_run

    class Stop(Exception):
        pass

    closed, seen = [], {}

    class Warm:
        def close(self) -> None:
            closed.append(True)

    warmed = {"/some/town": Warm()}
    monkeypatch.setattr(warmup, "warm_resimulators", lambda files, provider: warmed)

    def from_specs(specs, samples, **kwargs):
        seen.update(kwargs)
        raise Stop

    monkeypatch.setattr(run_module.Runner, "from_specs", staticmethod(from_specs))
    args = build_parser().parse_args(["cf", "run", str(STOPPED_CAR), "--out", str(tmp_path / "out")])
    with pytest.raises(Stop):
        cmd_cf_run(args)
    assert seen["resimulators"] is warmed and seen["resimulate"] is True
    assert closed == [True], "a runner that failed to start stops the warm worker"


def test_the_demo_warms_the_paper_scenarios_before_drawing(monkeypatch, tmp_path, demo_cache):
    import runner.resim_warmup as warmup
    import runner.single.run as run_module
    from runner.shipped import shipped_scenarios
    from xhgp.cli import build_parser
    from xhgp.cli.data import cmd_demo

    class Stop(Exception):
        pass

    asked, seen, closed = [], {}, []

    class Warm:
        def close(self) -> None:
            closed.append(True)

    warmed = {"/some/town": Warm()}

    def warm(files, provider):
        asked.append(list(files))
        assert not (tmp_path / "scene.png").exists(), "warmed before the scene is drawn"
        return warmed

    def from_checkpoint(*args, **kwargs):
        seen.update(kwargs)
        raise Stop

    monkeypatch.setattr(warmup, "warm_resimulators", warm)
    monkeypatch.setattr(run_module.Runner, "from_checkpoint", staticmethod(from_checkpoint))
    with pytest.raises(Stop):
        cmd_demo(build_parser().parse_args(["demo", "--out", str(tmp_path)]))
    assert asked == [shipped_scenarios("paper")] and seen["resimulators"] is warmed
    assert (tmp_path / "scene.png").is_file() and closed == [True]
