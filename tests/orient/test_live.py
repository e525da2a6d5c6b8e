"""The background heading trainer: it learns from what it is fed, reports, and ends cleanly."""

import time

import pytest
from tests.orient.test_steps import blob_wander

from camservo.orient.config import (
    LiveTrainConfig,
    OrientLabelConfig,
    OrientNetConfig,
    OrientTrainConfig,
)
from camservo.orient.live import HeadingLearner

TRAIN = OrientTrainConfig(
    net=OrientNetConfig(crop_px=32), frozen_blocks=15, feature_copies=2, batch=16, workers=0
)
LABELS = OrientLabelConfig(interval_s=0.5, min_move_px=5, turn_pad_s=0.3)


def live(**over) -> LiveTrainConfig:
    base = {"round_s": 10.0, "val_chunk_s": 4.0, "val_every": 3, "frames_per_s": 10.0}
    return LiveTrainConfig(**(base | over))


def feed(learner: HeadingLearner, seconds: float) -> None:
    for frame, box, command in blob_wander(seconds):
        learner.add(frame, box, command)


def wait_for_status(learner: HeadingLearner, rounds: int, timeout_s: float = 240.0) -> None:
    # Generous: a round trains in a child process, which a loaded machine slows many-fold.
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        learner.poll()
        assert learner.error is None, learner.error
        if learner.latest is not None and learner.latest.round >= rounds:
            return
        time.sleep(0.1)
    pytest.fail(f"no round {rounds} within {timeout_s} s")


@pytest.mark.slow
def test_the_learner_trains_rounds_on_the_labels_so_far_and_keeps_its_best(tmp_path):
    with HeadingLearner(tmp_path, TRAIN, LABELS, live(patience_rounds=50)) as learner:
        feed(learner, 45.0)
        wait_for_status(learner, 2)
        status = learner.latest
        assert status.labelled > status.train_frames > status.val_frames > 0
        assert status.wander_s >= 20.0
        assert status.best_median_deg <= status.val_median_deg + 1e-9
        assert not learner.done(status.wander_s)  # patience 50: it has not stopped improving
    assert (tmp_path / "orientation.pt").is_file()


@pytest.mark.slow
def test_the_wander_may_end_once_the_error_stops_improving(tmp_path):
    # min_gain 90 degrees: no round can improve on the first, so it has stopped after one.
    cfg = live(patience_rounds=1, min_gain_deg=90.0, min_minutes=0.0)
    with HeadingLearner(tmp_path, TRAIN, LABELS, cfg) as learner:
        feed(learner, 25.0)
        wait_for_status(learner, 2)
        assert learner.latest.stopped_improving and learner.done(learner.latest.wander_s)


@pytest.mark.slow
def test_not_before_min_minutes(tmp_path):
    cfg = live(patience_rounds=1, min_gain_deg=90.0, min_minutes=5.0)
    with HeadingLearner(tmp_path, TRAIN, LABELS, cfg) as learner:
        feed(learner, 25.0)
        wait_for_status(learner, 2)
        assert learner.latest.stopped_improving and not learner.done(learner.latest.wander_s)


@pytest.mark.slow
def test_close_ends_the_trainer_promptly_even_mid_round(tmp_path):
    learner = HeadingLearner(tmp_path, TRAIN, LABELS, live())
    feed(learner, 30.0)  # a round is due: the child is busy when it is asked to stop
    t0 = time.monotonic()
    learner.close()
    assert time.monotonic() - t0 < 15.0
    assert not learner._proc.is_alive()
    learner.close()  # twice is harmless


def test_a_full_queue_drops_frames_instead_of_blocking(tmp_path):
    cfg = live(queue_frames=10, round_s=600.0)
    with HeadingLearner(tmp_path, TRAIN, LABELS, cfg) as learner:
        learner._proc.terminate()  # nobody reads the queue any more
        learner._proc.join()
        t0 = time.monotonic()
        feed(learner, 10.0)
        assert time.monotonic() - t0 < 5.0
        assert learner.dropped > 0


def test_frames_are_handed_over_at_most_frames_per_s(tmp_path):
    with HeadingLearner(tmp_path, TRAIN, LABELS, live(frames_per_s=2.0, round_s=600.0)) as lr:
        lr._proc.terminate()
        lr._proc.join()
        sent = []
        lr._in.put_nowait = sent.append  # what would have gone to the child
        feed(lr, 10.0)  # 100 frames at 10 a second
        assert 19 <= len(sent) <= 21


@pytest.mark.slow
def test_learning_while_wandering_trains_its_own_split_of_the_pretrained_lite0(tmp_path):
    whole = TRAIN.model_copy(update={"frozen_blocks": None})
    with HeadingLearner(tmp_path, whole, LABELS, live(frozen_blocks=14)) as learner:
        assert learner.train.frozen_blocks == 14
    untrained = OrientTrainConfig(net=OrientNetConfig(pretrained=False), frozen_blocks=None)
    with pytest.raises(ValueError, match="pretrained efficientnet_lite0"):
        HeadingLearner(tmp_path, untrained, LABELS, live())
