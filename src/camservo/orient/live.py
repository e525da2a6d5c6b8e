"""Learning the heading while the robot wanders: a trainer in a child process.

The wander loop hands every frame's time, box, turn command and crop to a
`HeadingLearner`, which never blocks the loop: it queues them (a full queue drops the
frame) for a child process that runs at a lower priority on one thread. Every
`round_s` seconds of wandering the child labels what it has (the box-to-box labels of
`camservo label orientation`), runs the frozen blocks once on each new labelled crop and
its augmented copies, trains the blocks after them for a few epochs, and sends back its
validation median. Validation is every `val_every`-th chunk of `val_chunk_s` seconds.
Once `patience_rounds` rounds bring no better median, the wander may end.

The child trains with its own split (`orient_live.frozen_blocks`), whatever the deployed
model's is: its error only has to tell when more wandering stops helping. Its best model
is kept in its folder (orientation.pt); `camservo train orientation` then trains the
deployed model on the whole recording.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from camservo.orient.config import LiveTrainConfig, OrientLabelConfig, OrientTrainConfig
from camservo.orient.crops import square_crop
from camservo.types import Box, Frame, Twist

CLOSE_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class HeadingTraining:
    """What the background trainer needs: the deployment's three heading sections."""

    train: OrientTrainConfig
    labels: OrientLabelConfig
    live: LiveTrainConfig


@dataclass(frozen=True)
class LiveStatus:
    round: int
    wander_s: float
    labelled: int
    train_frames: int
    val_frames: int
    val_median_deg: float
    best_median_deg: float
    stopped_improving: bool


class HeadingLearner:
    """The parent's side: feed frames, read statuses, close. Safe to close twice."""

    def __init__(
        self,
        out_dir: Path,
        train: OrientTrainConfig,
        labels: OrientLabelConfig,
        live: LiveTrainConfig,
    ) -> None:
        import multiprocessing as mp

        if not train.net.pretrained or train.net.backbone != "efficientnet_lite0":
            raise ValueError("learning while wandering needs the pretrained efficientnet_lite0")
        train = train.model_copy(update={"frozen_blocks": live.frozen_blocks})
        self.train, self.live = train, live
        ctx = mp.get_context("spawn")  # no fork of a process that holds cameras and sockets
        self._in = ctx.Queue(maxsize=live.queue_frames)
        self._out = ctx.Queue()
        settings = [c.model_dump_json() for c in (train, labels, live)]
        self._proc = ctx.Process(
            target=_child_main,
            args=(self._in, self._out, str(out_dir), *settings),
            name="camservo-heading-learner",
            daemon=True,
        )
        self._proc.start()
        self._next_t_s: float | None = None
        self.latest: LiveStatus | None = None
        self.dropped = 0
        self.error: str | None = None

    def add(self, frame: Frame, box: Box | None, sent: Twist) -> None:
        """Hand over one frame of the wander, at most live.frames_per_s of them."""
        if self._next_t_s is not None and frame.t_s < self._next_t_s:
            return
        self._next_t_s = frame.t_s + 1.0 / self.live.frames_per_s
        net = self.train.net
        crop = None if box is None else square_crop(frame.image_bgr, box, net.margin, net.crop_px)
        xyxy = None if box is None else tuple(float(v) for v in box.xyxy_px)
        try:
            self._in.put_nowait((frame.t_s, xyxy, sent.omega_radps, crop))
        except queue.Full:
            self.dropped += 1

    def poll(self) -> list[LiveStatus]:
        """The statuses the trainer sent since the last poll (never waits)."""
        fresh = []
        while True:
            try:
                item = self._out.get_nowait()
            except (queue.Empty, OSError, ValueError):
                break
            if isinstance(item, str):
                self.error = item
            else:
                fresh.append(LiveStatus(**item))
        if fresh:
            self.latest = fresh[-1]
        return fresh

    def done(self, wander_s: float) -> bool:
        """True once the validation error stopped improving, after live.min_minutes."""
        stopped = self.latest is not None and self.latest.stopped_improving
        return stopped and wander_s >= self.live.min_minutes * 60.0

    def close(self) -> None:
        """Stop the trainer: asked first, then terminated if it does not end in time."""
        if self._proc.pid is None or not self._proc.is_alive():
            self.poll()
            return
        with contextlib.suppress(queue.Full, OSError, ValueError):
            self._in.put(None, timeout=1.0)
        self._proc.join(CLOSE_TIMEOUT_S)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(CLOSE_TIMEOUT_S)
        self.poll()
        self._in.cancel_join_thread()  # frames still queued are not worth waiting for

    def __enter__(self) -> HeadingLearner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _child_main(in_q, out_q, out_dir: str, train_json: str, labels_json: str, live_json: str):
    # Ctrl-C reaches the whole process group: the parent decides when this one ends.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(10)
    import torch

    torch.set_num_threads(1)
    try:
        learner = _Learner(
            Path(out_dir),
            OrientTrainConfig.model_validate_json(train_json),
            OrientLabelConfig.model_validate_json(labels_json),
            LiveTrainConfig.model_validate_json(live_json),
        )
        learner.run(in_q, out_q)
    except Exception as err:  # one line to the parent, which reports it
        out_q.put(f"the heading trainer stopped: {type(err).__name__}: {err}")


class _Learner:
    """The child's side: the frames so far, their features, the network being trained."""

    def __init__(
        self,
        out_dir: Path,
        train: OrientTrainConfig,
        labels: OrientLabelConfig,
        live: LiveTrainConfig,
    ) -> None:
        import torch

        from camservo.orient.features import prefix_session
        from camservo.orient.model import OrientationNet
        from camservo.orient.train import trainable_after

        self.out_dir, self.train, self.labels, self.live = out_dir, train, labels, live
        out_dir.mkdir(parents=True, exist_ok=True)
        self.session = prefix_session(train, out_dir, threads=1)
        torch.manual_seed(train.seed)
        self.net = OrientationNet(train.net)
        params = trainable_after(self.net, train.frozen_blocks)
        self.optimiser = torch.optim.AdamW(params, lr=train.lr, weight_decay=train.weight_decay)
        # A constant rate: the set grows every round, there is no end to decay towards.
        self.schedule = torch.optim.lr_scheduler.LambdaLR(self.optimiser, lambda _: 1.0)
        self.rng = np.random.default_rng(train.seed)
        self.times, self.boxes, self.omegas, self.crops = [], [], [], {}
        self.features: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.rounds = self.since_best = 0
        self.best = float("inf")

    def run(self, in_q, out_q) -> None:
        parent = os.getppid()
        next_round_s = None
        while True:
            try:
                item = in_q.get(timeout=1.0)
            except queue.Empty:
                if os.getppid() != parent:
                    return  # the parent is gone without closing us
                continue
            if item is None:
                return
            t_s, xyxy, omega, crop = item
            if crop is not None:
                self.crops[len(self.times)] = crop
            self.times.append(t_s)
            self.boxes.append(xyxy if xyxy is not None else (np.nan,) * 4)
            self.omegas.append(omega)
            next_round_s = t_s + self.live.round_s if next_round_s is None else next_round_s
            if t_s >= next_round_s:
                status = self.round()
                if status is not None:
                    out_q.put(asdict(status))
                next_round_s = t_s + self.live.round_s

    def round(self) -> LiveStatus | None:
        from camservo.orient.metrics import error_summary
        from camservo.orient.train import features_epoch, predict_features

        idx, phi = self._labels()
        since_s = np.asarray(self.times)[idx] - self.times[0]
        chunk = (since_s // self.live.val_chunk_s).astype(int)
        is_val = chunk % self.live.val_every == self.live.val_every - 1
        train, val = idx[~is_val], idx[is_val]
        if len(train) < 2 or len(val) < 1:
            return None
        self._featurise(idx, phi, set(val.tolist()))
        copies = np.stack([np.stack([f[0], *f[1]]) for f in map(self.features.get, train)], 1)
        copies_phi = np.stack(
            [np.concatenate([[phi[i]], self.features[i][2]]) for i in train], 1
        ).astype(np.float32)
        for _ in range(self.live.epochs_per_round):
            features_epoch(
                self.net, self.train, copies, copies_phi, self.optimiser, self.schedule, self.rng
            )
        val_features = np.stack([self.features[i][0] for i in val])
        phi_hat = predict_features(self.net, self.train.frozen_blocks, val_features)
        median = error_summary(phi_hat, phi[val])["median_deg"]
        self.rounds += 1
        if median < self.best - self.live.min_gain_deg:
            self.best, self.since_best = median, 0
            self._save()
        else:
            self.since_best += 1
        return LiveStatus(
            round=self.rounds,
            wander_s=float(self.times[-1] - self.times[0]),
            labelled=len(idx),
            train_frames=len(train),
            val_frames=len(val),
            val_median_deg=float(median),
            best_median_deg=float(self.best),
            stopped_improving=self.since_best >= self.live.patience_rounds,
        )

    def _labels(self) -> tuple[np.ndarray, np.ndarray]:
        """Labelled frames that have a crop, and every frame's heading label (NaN: none)."""
        from camservo.orient.steps import WanderTrack

        commands = [(t, Twist(0.0, w)) for t, w in zip(self.times, self.omegas, strict=True)]
        boxes = np.asarray(self.boxes, float)
        track = WanderTrack(self.out_dir, np.asarray(self.times), boxes, commands)
        phi = track.labels(self.labels).phi_rad
        idx = np.array([i for i in np.flatnonzero(np.isfinite(phi)) if i in self.crops], int)
        return idx, phi

    def _featurise(self, idx: np.ndarray, phi: np.ndarray, val: set[int]) -> None:
        """Features of each new labelled crop, and of its augmented copies if it trains."""
        from camservo.orient.dataset import CropDataset, plain_transform, train_augmentations
        from camservo.orient.features import run_prefix

        new = np.array([i for i in idx if i not in self.features], int)
        if not len(new):
            return
        crops = np.stack([self.crops[i] for i in new])
        plain, _ = run_prefix(self.session, CropDataset(crops, phi[new], plain_transform()))
        augment = train_augmentations(self.train.box_jitter, self.train.erase_p)
        copies, copies_phi = [], []
        for _ in range(self.train.feature_copies - 1):
            dataset = CropDataset(crops, phi[new], augment, self.train.mirror)
            f, p = run_prefix(self.session, dataset)
            copies.append(f)
            copies_phi.append(p)
        for k, i in enumerate(new):
            self.features[int(i)] = (
                plain[k],
                tuple(c[k] for c in copies) if int(i) not in val else (),
                np.array([p[k] for p in copies_phi]) if int(i) not in val else np.zeros(0),
            )

    def _save(self) -> None:
        import torch

        state = {"config": self.train.net.model_dump(), "state_dict": self.net.state_dict()}
        partial = self.out_dir / "orientation.partial.pt"
        torch.save(state, partial)
        partial.replace(self.out_dir / "orientation.pt")
        (self.out_dir / "live_metrics.json").write_text(
            json.dumps({"round": self.rounds, "val_median_deg": self.best}, indent=1) + "\n"
        )
