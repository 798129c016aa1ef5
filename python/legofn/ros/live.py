"""The live run loop behind `legofn ros`, free of any ROS client library.

A transport (legofn.ros.ros1 for rospy; an rclpy one would be the same size) hands each received
cloud to `LiveRun.submit` on its subscriber thread and does nothing else there. The scans wait in
a bounded queue (when the pipeline falls behind the oldest one is dropped and counted, so memory
and latency stay bounded) and a pipeline thread drives the same RunLoop as `legofn run`, so the
run folder is the one `legofn run` writes, plus a latency_ms column in timing.csv (receipt to
odometry published). Odometry goes out on the pipeline thread; the path, the voxelised map and
the loops are built and published on a third thread from copies taken between scans. The
checks a received cloud passes before it reaches the pipeline are in cloud_checks.py.
"""

from __future__ import annotations

import collections
import dataclasses
import queue
import threading
import time
from pathlib import Path
from typing import Protocol

import numpy as np

from legofn.errors import InputError, LegofnError
from legofn.ros.cloud_checks import BadMessage, cloud_to_frame
from legofn.runner import RunLoop, RunOptions

AUTO_SENSOR_SCANS = 3  # `--sensor auto` looks at the first scans before the pipeline starts
MAP_PERIOD_S = 1.0  # the map is republished at most this often
PATH_PERIOD_S = 1.0  # and the path, except right after a loop optimisation
SAVE_WAIT_S = 1.0  # a save lets queued scans through first, but waits no longer than this
QUEUE_SIZE = 10  # scans waiting for the pipeline (1 s of a 10 Hz sensor)


@dataclasses.dataclass
class Scan:
    """A received cloud. `cloud` has PointCloud2's fields: fields (name, offset, datatype,
    count), is_bigendian, point_step, row_step, width, height, data."""

    cloud: object
    stamp_s: float
    frame_id: str
    received_s: float  # time.perf_counter() when the subscriber got it
    stamp: object = None  # the header's stamp as the transport has it (republished unchanged)
    number: int = 0  # order of receipt, from 0 (set by LiveRun.submit), for messages


class Outputs(Protocol):
    """What a transport publishes. Poses are T_map_lidar, map = the first scan's LiDAR frame."""

    def odometry(self, scan: Scan, T_map_lidar: np.ndarray) -> None: ...  # and TF
    def path(self, stamps_s: np.ndarray, T_map_lidar: np.ndarray) -> None: ...
    def map(self, points: np.ndarray) -> None: ...  # (N, 3) float32, map_voxel_m apart
    def loops(self, segments: np.ndarray) -> None: ...  # (K, 2, 3) query, match positions
    def wanted(self, name: str) -> bool: ...  # does anyone listen to "path", "map" or "loops"


class _Save:
    def __init__(self):
        self.done = threading.Event()
        self.asked_s = time.monotonic()
        self.result: dict | None = None
        self.error: str | None = None


class LiveRun:
    """Scans in (`submit`), published results out, one run folder written by `save` and
    `close`. `make_pipeline(frames)` builds the Pipeline; it gets the first scans when the sensor
    is detected from them (`auto_frames` > 0), else an empty list before the first scan."""

    def __init__(
        self,
        make_pipeline,
        options: RunOptions,
        outputs: Outputs,
        topic: str,
        log=print,
        warn=None,
        queue_size: int = QUEUE_SIZE,
        auto_frames: int = 0,
        report: bool = True,
        on_fatal=None,
    ):
        self._make_pipeline = make_pipeline
        self._options = options
        self._outputs = outputs
        self._topic = topic
        self._log = log
        self._warn = warn or log
        self._auto_frames = auto_frames
        self._report = report
        self._on_fatal = on_fatal or (lambda reason: None)
        self._queue: queue.Queue[Scan] = queue.Queue(maxsize=queue_size)
        self._submit_lock = threading.Lock()
        self.received = 0
        self.dropped = 0
        self.bad: collections.Counter[str] = collections.Counter()
        self.latencies_ms: list[float] = []
        self._built: tuple | None = None  # (pipeline, resolved config, sensor reason)
        self._run: RunLoop | None = None
        self._pending: list[tuple[object, Scan]] = []  # frames waiting for the sensor detection
        self._last_stamp_s = -np.inf
        self._last_map_s = self._last_path_s = -np.inf
        self._map_dirty = self._path_dirty = False
        self._loops_accepted = 0
        self._saves: collections.deque[_Save] = collections.deque()
        self._stop = threading.Event()
        self.failed: str | None = None  # set when the run cannot go on (no pipeline)
        self._slots: dict[str, object] = {}
        self._slots_changed = threading.Condition()
        self._worker = threading.Thread(target=self._work, name="legofn-pipeline", daemon=True)
        self._publisher = threading.Thread(
            target=self._publish_loop, name="legofn-publish", daemon=True
        )

    # -- subscriber side --------------------------------------------------------------------

    def start(self) -> None:
        if self._auto_frames == 0:
            self._build_pipeline([])  # a bad sensor or config fails here, before any scan
        self._worker.start()
        self._publisher.start()

    def submit(self, scan: Scan) -> None:
        """Called on the subscriber thread: queue the scan, dropping the oldest when full."""
        with self._submit_lock:
            scan.number = self.received
            self.received += 1
            try:
                self._queue.put_nowait(scan)
                return
            except queue.Full:
                pass
            try:
                self._queue.get_nowait()
                self.dropped += 1
            except queue.Empty:
                pass
            self._queue.put_nowait(scan)
        if self.dropped == 1 or self.dropped % 100 == 0:
            self._warn(f"falling behind: dropped {self.dropped} scan(s) so far (queue full)")

    # -- save and shutdown ------------------------------------------------------------------

    def save(self, timeout_s: float = 60.0) -> tuple[bool, str]:
        """Writes the run folder (from any thread); returns (success, message)."""
        request = _Save()
        self._saves.append(request)
        if not self._worker.is_alive():  # not started, or closed: nothing runs meanwhile
            self._serve_saves(force=True)
        if not request.done.wait(timeout_s):
            return False, f"save timed out after {timeout_s:.0f} s"
        if request.error:
            return False, request.error
        self._write_report()
        frames = request.result["frames"] if request.result else 0
        return True, f"saved {frames} scans to {self._options.out_dir}"

    def close(self, timeout_s: float = 60.0) -> dict | None:
        """Processes the scans still queued, stops the threads and writes the run folder.
        Returns summary.json's dict (None when no scan was processed)."""
        self._stop.set()
        if self._worker.is_alive():
            self._worker.join(timeout_s)
        with self._slots_changed:
            self._slots_changed.notify_all()
        if self._publisher.is_alive():
            self._publisher.join(timeout_s)
        if self._run is None:
            return None
        summary = self._run.finish(self._extra_summary())
        self._write_report()
        return summary

    def _write_report(self) -> None:
        if not self._report:
            return
        from legofn.report import write_report

        try:
            write_report(self._options.out_dir)
        except (LegofnError, ValueError, OSError) as e:  # the run folder is complete without it
            self._warn(f"no report written: {e}")

    def _extra_summary(self) -> dict:
        lat = np.asarray(self.latencies_ms)
        latency = {}
        if len(lat):
            latency = {
                "mean": round(float(lat.mean()), 3),
                "p50": round(float(np.percentile(lat, 50)), 3),
                "p95": round(float(np.percentile(lat, 95)), 3),
                "max": round(float(lat.max()), 3),
            }
        return {
            "topic": self._topic,
            "scans_received": self.received,
            "scans_dropped": self.dropped,
            "bad_messages": dict(self.bad),
            "latency_ms": latency,
        }

    # -- pipeline thread --------------------------------------------------------------------

    def _work(self) -> None:
        while True:
            try:
                scan = self._queue.get(timeout=0.05)
            except queue.Empty:
                scan = None
            if scan is not None and self.failed is None:
                try:
                    self._handle(scan)
                except Exception as e:  # a bug must not take the node down: skip the scan
                    self._skip("internal error", self._topic, repr(e))
            self._serve_saves()
            if self._stop.is_set() and self._queue.empty():
                self._serve_saves(force=True)
                return

    def _serve_saves(self, force: bool = False) -> None:
        if not self._saves:
            return
        if not force and not self._queue.empty():
            if time.monotonic() - self._saves[0].asked_s < SAVE_WAIT_S:
                return  # let the queued scans through first
        while self._saves:
            request = self._saves.popleft()
            try:
                if self._run is None:
                    request.error = self.failed or "no scan processed yet: nothing to save"
                else:
                    request.result = self._run.snapshot(self._extra_summary())
                    self._after_scan({}, flush=True)  # subscribers see what was saved
            except LegofnError as e:
                request.error = str(e)
            request.done.set()

    def _build_pipeline(self, frames: list) -> None:
        try:
            self._built = self._make_pipeline(frames)
        except LegofnError as e:
            self.failed = str(e)
            self._on_fatal(self.failed)
            raise
        pipeline, _, sensor_reason = self._built
        self._log(f"sensor {pipeline.sensor.name} ({sensor_reason}); run folder {self.out_dir}")

    @property
    def out_dir(self) -> Path:
        return Path(self._options.out_dir)

    def _handle(self, scan: Scan) -> None:
        index = self.received_frames()
        source = f"{self._topic} message {scan.number}"
        frame = self._to_frame(scan, index, source)
        if frame is None:
            return
        self._last_stamp_s = scan.stamp_s
        if self._run is None:
            self._pending.append((frame, scan))
            if len(self._pending) < self._auto_frames:
                return
            if self._built is None:
                try:
                    self._build_pipeline([f for f, _ in self._pending])
                except LegofnError:
                    return
            # The run folder appears with the first usable scan.
            pipeline, config, _ = self._built
            self._run = RunLoop(
                pipeline, self._options, config, dataset_name=self._topic, warn=self._warn
            )
            pending, self._pending = self._pending, []
            for f, s in pending:
                self._process(f, s)
            return
        self._process(frame, scan)

    def received_frames(self) -> int:
        done = self._run.state.frames_done if self._run is not None else 0
        return done + len(self._pending)

    def _to_frame(self, scan: Scan, index: int, source: str):
        """The scan as a Frame, or None (logged, counted) when it is unusable."""
        try:
            return cloud_to_frame(scan.cloud, scan.stamp_s, self._last_stamp_s, index, source)
        except BadMessage as e:
            return self._skip(e.kind, source, e.detail)

    def _skip(self, kind: str, source: str, detail: str) -> None:
        self.bad[kind] += 1
        if self.bad[kind] == 1:
            self._warn(
                f"skipping {source}: {detail} (later '{kind}' messages are skipped without a "
                "message and counted in summary.json's bad_messages)"
            )
        return None

    def _process(self, frame, scan: Scan) -> None:
        seen: dict = {}

        def publish(T, info):
            self._outputs.odometry(scan, T)
            latency_ms = (time.perf_counter() - scan.received_s) * 1e3
            self.latencies_ms.append(latency_ms)
            seen["info"] = info
            return {"latency": latency_ms}

        try:
            self._run.step(frame.index, frame, publish)
        except InputError as e:
            self._skip("rejected by the pipeline", frame.source, str(e))
            return
        info = seen.get("info", {})
        self._after_scan(info)

    def _after_scan(self, info: dict, flush: bool = False) -> None:
        """Copies what the publisher thread needs (the pipeline is only touched here): the path
        right after a loop optimisation, else at most once a second; the map at most once a
        second after new keyframes; the loops when one was tried; everything on `flush` (a
        save). Path and map only while someone subscribes (they are latched, and a new
        subscriber gets the next one within a second)."""
        pipeline = self._run.pipeline
        loop_closed = bool(info.get("loop_closed")) or flush
        keyframe = bool(info.get("is_keyframe")) or loop_closed
        self._map_dirty |= keyframe
        self._path_dirty = True
        now = time.monotonic()
        updates: dict[str, object] = {}
        poses = None
        wanted = self._outputs.wanted
        path_due = loop_closed or now - self._last_path_s >= PATH_PERIOD_S
        map_due = flush or now - self._last_map_s >= MAP_PERIOD_S
        if self._path_dirty and path_due and wanted("path"):
            self._last_path_s, self._path_dirty = now, False
            poses = pipeline.trajectory()
            updates["path"] = (np.asarray(self._run.state.timestamps[: len(poses)]), poses)
        if loop_closed or info.get("loop_candidates", 0):
            accepted = [e for e in pipeline.loop_events() if e["accepted"]]
            if loop_closed or len(accepted) != self._loops_accepted:
                self._loops_accepted = len(accepted)
                poses = pipeline.trajectory() if poses is None else poses
                segments = [[poses[e["query"]][:3, 3], poses[e["match"]][:3, 3]] for e in accepted]
                updates["loops"] = np.array(segments).reshape(-1, 2, 3)
        if self._map_dirty and map_due and wanted("map"):
            self._last_map_s, self._map_dirty = now, False
            updates["map"] = pipeline.map()
        if updates:
            with self._slots_changed:
                self._slots.update(updates)
                self._slots_changed.notify()

    # -- publisher thread -------------------------------------------------------------------

    def _publish_loop(self) -> None:
        while True:
            with self._slots_changed:
                while not self._slots and not (self._stop.is_set() and not self._worker.is_alive()):
                    self._slots_changed.wait(0.2)
                if not self._slots:
                    return
                slots, self._slots = self._slots, {}
            for name, value in slots.items():
                try:
                    if name == "path":
                        self._outputs.path(*value)
                    elif name == "map":
                        self._outputs.map(np.asarray(value, dtype=np.float32).reshape(-1, 3))
                    else:
                        self._outputs.loops(value)
                except Exception as e:  # a transport error must not stop the node
                    self._skip(f"publishing {name} failed", self._topic, repr(e))
