"""Re-simulation of town samples with SUMO: the unedited replay reproduces the recorded future, and world
edits change the simulated future the way traffic does."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from xhgp.errors import UserError
from xhgp.resim.resimulate import ResimQuery, Resimulator, identity_errors, sample_step
from xhgp.resim.world_edits import InsertVehicle, RemoveAgent
from xhgp.synth.resim_bundle import RESIM_DIR, open_bundle

QUEUED = "7831ec094637ae038e044c5db423b6c3_6e3698223dfd086ae8a3a4aeb50b33e3"  # waits 7 m behind a stopped car
QUEUE_LEADER = "a13725589bb2"
MOVING = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"  # the stopped-vehicle scenario's


@pytest.fixture(scope="module")
def demo(demo_cache):
    from xhgp.data.provider import SceneProvider

    dataset = SceneProvider().dataset(None, None)
    bundle = open_bundle(dataset.nusc.dataroot)
    with Resimulator(bundle) as resim:
        yield dataset, bundle, resim


def _focal(dataset, bundle, answer, token):
    scene = dataset.scene(token)
    return scene, scene.to_local(answer.agents[bundle.sumo_id(scene.instance_token)].xy)


def test_the_demo_keeps_what_resimulation_needs(demo):
    dataset, bundle, _ = demo
    assert bundle is not None and bundle.seed == 7
    instances = {r["token"] for r in dataset.nusc.instance}
    assert instances == set(bundle.agents), "every instance maps to its SUMO agent"


def test_an_unedited_replay_reproduces_the_recorded_future(demo):
    dataset, bundle, resim = demo
    tokens = dataset.splits["mini_train"][::97] + dataset.splits["mini_val"][::61]
    errors = identity_errors(dataset, bundle, tokens, resim)
    assert len(errors) >= 25
    assert max(e.max_m for e in errors) < 0.005, "annotations are rounded to 1 mm, FCD to 1 cm"


def test_a_query_alone_and_in_a_batch_give_the_same_future(demo):
    dataset, _bundle, resim = demo
    steps = sorted(
        sample_step(dataset.nusc, dataset.scene(t).sample_token) for t in dataset.splits["mini_val"][:400:80]
    )
    queries = [ResimQuery(str(s), s) for s in steps]
    batch = resim.run(queries)
    alone = resim.run([queries[2]])[0]  # earlier than where the replay stands: it starts again
    later = resim.run([queries[4]])[0]  # later: the worker continues the same replay
    for answer, expected in ((alone, batch[2]), (later, batch[4])):
        assert set(answer.agents) == set(expected.agents)
        for aid, future in answer.agents.items():
            np.testing.assert_array_equal(future.xy, expected.agents[aid].xy)


def test_a_warmed_replay_answers_as_a_cold_one(demo):
    dataset, bundle, _ = demo
    steps = sorted(
        sample_step(dataset.nusc, dataset.scene(t).sample_token) for t in dataset.splits["mini_val"][:400:80]
    )
    queries = [ResimQuery("a", steps[1]), ResimQuery("b", steps[3])]
    with Resimulator(bundle) as cold:
        expected = cold.run(queries)
    for warm_to in (steps[1], steps[2], steps[4]):  # at the first sample, between, past both (starts again)
        with Resimulator(bundle) as warm:
            assert warm.warm(warm_to).result() == warm_to
            for answer, want in zip(warm.run(queries), expected, strict=True):
                assert set(answer.agents) == set(want.agents)
                for aid, future in answer.agents.items():
                    np.testing.assert_array_equal(future.xy, want.agents[aid].xy)


def test_removing_the_car_a_queued_focal_car_waits_behind_lets_it_move_off(demo):
    dataset, bundle, resim = demo
    scene = dataset.scene(QUEUED)
    leader = next(a for a in scene.agents if a.instance_token.startswith(QUEUE_LEADER))
    step = sample_step(dataset.nusc, scene.sample_token)
    kept, removed = resim.run(
        [
            ResimQuery("kept", step),
            ResimQuery("removed", step, (RemoveAgent(bundle.sumo_id(leader.instance_token)),)),
        ]
    )
    assert np.linalg.norm(scene.focal.future[-1]) < 0.1, "recorded: it stays in the queue"
    _, kept_future = _focal(dataset, bundle, kept, QUEUED)
    _, moved = _focal(dataset, bundle, removed, QUEUED)
    assert np.linalg.norm(kept_future[-1]) < 0.1
    assert moved[-1, 1] > 5.0, f"moves up into the gap: {moved[-1]}"
    assert bundle.sumo_id(leader.instance_token) not in removed.agents


def test_a_stopped_car_inserted_ahead_makes_the_focal_car_stop_behind_it(demo):
    dataset, bundle, resim = demo
    scene = dataset.scene(MOVING)
    ahead = scene.to_global(np.array([[0.0, 0.0], [0.0, 15.0]]))
    yaw = float(np.arctan2(*(ahead[1] - ahead[0])[::-1]))
    car = InsertVehicle("blocker", "car", (float(ahead[1, 0]), float(ahead[1, 1])), yaw, 0.0, stopped=True)
    step = sample_step(dataset.nusc, scene.sample_token)
    (answer,) = resim.run([ResimQuery("stop", step, (car,))])
    assert answer.refused is None
    _, future = _focal(dataset, bundle, answer, MOVING)
    speed = np.linalg.norm(np.diff(future, axis=0), axis=1) / 0.5
    assert np.linalg.norm(scene.focal.future[-1]) > 20.0, "recorded: it drives on"
    assert speed[-4:].max() < 0.3, "simulated: it has stopped"
    rear = 15.0 - 4.6 / 2
    assert future[-1, 1] + 4.6 / 2 < rear, "its front stays behind the stopped car's rear"
    blocker = scene.to_local(answer.agents["blocker"].xy)
    np.testing.assert_allclose(blocker, np.tile([0.0, 15.0], (12, 1)), atol=0.05)


def test_branches_simulated_at_once_answer_as_one_at_a_time(demo):
    dataset, bundle, _ = demo
    tokens = dataset.splits["mini_val"][:300:37]
    queries = []
    for token in tokens:
        scene = dataset.scene(token)
        step = sample_step(dataset.nusc, scene.sample_token)
        ahead = scene.to_global(np.array([[0.0, 0.0], [0.0, 20.0]]))
        yaw = float(np.arctan2(*(ahead[1] - ahead[0])[::-1]))
        car = InsertVehicle(f"x-{token[:6]}", "car", (float(ahead[1, 0]), float(ahead[1, 1])), yaw, 0.0, True)
        queries += [ResimQuery(f"{token}/none", step), ResimQuery(f"{token}/car", step, (car,))]
    with Resimulator(bundle, branches=1) as one, Resimulator(bundle, branches=3) as three:
        expected, answers = one.run(queries), three.run(queries)
    assert sum(a.refused is None for a in expected) >= 12
    for answer, want in zip(answers, expected, strict=True):
        assert (answer.key, answer.refused, set(answer.agents)) == (want.key, want.refused, set(want.agents))
        for aid, future in answer.agents.items():
            np.testing.assert_array_equal(future.xy, want.agents[aid].xy)
            np.testing.assert_array_equal(future.speed, want.agents[aid].speed)


def test_a_slow_car_inserted_ahead_stays_slow_and_the_focal_car_follows_it(demo):
    dataset, bundle, resim = demo
    scene = dataset.scene(MOVING)
    on_path = int(np.argmax(np.linalg.norm(scene.focal.future, axis=1) > 15.0))  # on the recorded lane
    ahead = scene.to_global(scene.focal.future[on_path - 1 : on_path + 1])
    yaw = float(np.arctan2(*(ahead[1] - ahead[0])[::-1]))
    slow = 3.0
    car = InsertVehicle("slow", "car", (float(ahead[1, 0]), float(ahead[1, 1])), yaw, slow, stopped=False)
    step = sample_step(dataset.nusc, scene.sample_token)
    (answer,) = resim.run([ResimQuery("slow", step, (car,))])
    assert answer.refused is None
    track = scene.to_local(answer.agents["slow"].xy)
    track_speed = np.linalg.norm(np.diff(track, axis=0), axis=1) / 0.5
    assert track_speed.max() <= slow + 0.05, f"it never speeds up past its declared speed: {track_speed}"
    assert track_speed.mean() > 0.6 * slow, f"it drives on: {track_speed}"
    _, future = _focal(dataset, bundle, answer, MOVING)
    speed = np.linalg.norm(np.diff(future, axis=0), axis=1) / 0.5
    recorded = np.linalg.norm(np.diff(scene.focal.future, axis=0), axis=1) / 0.5
    assert recorded[-1] > 2 * slow, f"recorded: it drives faster than the slow car ({recorded[-1]:.1f} m/s)"
    assert speed[-1] < slow + 0.5, f"simulated: it follows at the slow car's speed ({speed})"
    gap = np.linalg.norm(track - future, axis=1)
    assert gap.min() > 4.6, f"it keeps more than a car's length behind the slow car: {gap}"


def test_an_impossible_insertion_is_refused_with_the_reason(demo):
    dataset, _bundle, resim = demo
    scene = dataset.scene(MOVING)
    off_road = scene.to_global(np.array([[40.0, 40.0]]))[0]
    car = InsertVehicle("lost", "car", (float(off_road[0]), float(off_road[1])), 0.0, 0.0, stopped=True)
    (answer,) = resim.run([ResimQuery("off", sample_step(dataset.nusc, scene.sample_token), (car,))])
    assert answer.refused and "lane" in answer.refused and not answer.agents


def test_a_dataroot_without_the_folder_has_no_bundle_and_a_broken_one_says_so(tmp_path, demo):
    dataset, _, _ = demo
    assert open_bundle(tmp_path) is None
    broken = tmp_path / RESIM_DIR
    shutil.copytree(dataset.nusc.dataroot + "/" + RESIM_DIR, broken)
    (broken / "simulation.json").write_text(json.dumps({"format": 99}))
    with pytest.raises(UserError, match="corrupt"):
        open_bundle(tmp_path)
    (broken / "agents.json").unlink()
    with pytest.raises(UserError, match=r"agents\.json"):
        open_bundle(tmp_path)


def test_a_branch_that_crashes_becomes_a_refused_answer(monkeypatch):
    import os
    import signal

    from xhgp.resim import worker as resim_worker

    monkeypatch.setattr(resim_worker, "_branch", lambda *args: os.kill(os.getpid(), signal.SIGKILL))
    answer = resim_worker._forked(None, None, ResimQuery("boom", 10))
    assert answer.refused == "SUMO crashed while simulating this edit (signal 9)" and not answer.agents


def test_a_freshly_synthesized_town_replays_its_recording(small_town, small_nusc):
    from xhgp.data.provider import SceneProvider

    bundle = open_bundle(small_town)
    assert {r["token"] for r in small_nusc.instance} == set(bundle.agents)
    dataset = SceneProvider().dataset(small_town, "v1.0-trainval")
    tokens = dataset.splits["val"][::60]
    errors = identity_errors(dataset, bundle, tokens)
    assert len(errors) >= 3 and max(e.max_m for e in errors) < 0.005


def test_resim_check_reports_the_identity_error_and_refuses_a_dataroot_without_the_folder(
    tmp_path, demo_root, demo_cache
):
    from tests.test_cli import _run

    proc = _run(["resim", "check", "--split", "mini_val", "--every", "100", "--quiet"], demo_cache)
    assert proc.returncode == 0, proc.stderr
    assert "samples of mini_val: focal future off by at most" in proc.stdout
    copy = tmp_path / "plain"
    shutil.copytree(demo_root, copy, ignore=shutil.ignore_patterns(RESIM_DIR))
    proc = _run(["resim", "check", "--dataroot", str(copy), "--quiet"], demo_cache)
    assert proc.returncode == 2 and "no re-simulation folder" in proc.stderr and not proc.stdout


def test_a_corrupt_network_is_one_clear_error_and_the_next_run_starts_afresh(tmp_path, demo):
    dataset, _, _ = demo
    broken = tmp_path / "root"
    shutil.copytree(Path(dataset.nusc.dataroot) / RESIM_DIR, broken / RESIM_DIR)
    net = broken / RESIM_DIR / "town.net.xml"
    net.write_text(net.read_text()[:5000])  # cut off mid-file
    with Resimulator(open_bundle(broken)) as resim:
        with pytest.raises(UserError, match=r"cannot load the recording's inputs.*xhgp synth"):
            resim.run([ResimQuery("q", 100)])
        net.write_text((Path(dataset.nusc.dataroot) / RESIM_DIR / "town.net.xml").read_text())
        (answer,) = resim.run([ResimQuery("q", 100)])
        assert answer.refused is None and answer.agents
