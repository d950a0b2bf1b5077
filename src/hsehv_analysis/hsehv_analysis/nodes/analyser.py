"""Analyser node: live ISO 18738-1 ride quality from an acceleration topic, and bag analysis.

Subscribes ``topic`` (sensor_msgs/Imu, geometry_msgs/AccelStamped or hsehv_msgs/CarState blocks per
``type``) and optionally ``sound_topic`` (std_msgs/Float64, dB(A)); publishes one
hsehv_msgs/RideQuality per run on ``ride_quality`` and the rolling Wd-weighted y peak-to-peak [m/s^2]
on ``ride_quality/live_y_pkpk`` (std_msgs/Float64) at ``live_rate``.

Three threads, so that nothing can pause the intake:

- **intake**: a raw subscription that no executor serves; its own thread waits on it and takes every
  message as bytes into a queue (nothing else runs there);
- **analysis**: decodes the queued bytes in numpy batches and runs the ROS-free
  :class:`~hsehv_analysis.iso.livestream.LiveAnalysis` (stream clock, run detection, the same
  analysis as for files), publishes results and the live value;
- **executor** (rclpy, multi-threaded): parameters, the sound level, and ``~/analyse_bag``
  (hsehv_msgs/srv/AnalyseBag), which runs the bag analysis in a warm worker process with a time
  budget (``bag_timeout``), one request at a time (the worker is started again after a timeout or a
  crash; bad requests are refused before it is asked).

Every RideQuality carries its loss accounting (``complete``, ``samples_expected``,
``samples_missing``, ``samples_dropped``, ``warnings``); see docs/live-analysis.md.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from typing import TYPE_CHECKING

import rclpy
from geometry_msgs.msg import AccelStamped
from hsehv_msgs.msg import AxisVibration, CarState, RideQuality
from hsehv_msgs.srv import AnalyseBag
from rclpy.callback_groups import CallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from hsehv_core.text import one_line
from hsehv_ros.entry import run, trace
from hsehv_ros.parameters import ParameterError, Parameters, Spec
from hsehv_ros.paths import PathRefused, check_readable
from hsehv_ros.publishing import publish_waiting
from hsehv_ros.qos import RELIABILITY, RESULT_QOS, stream_qos
from hsehv_ros.stamps import from_ns

if TYPE_CHECKING:
    from hsehv_analysis.iso.analysis import RunResult
    from hsehv_analysis.recordings.bagjob import BagWorker

# The analysis library (numpy, scipy, rosbags) is imported when the node is built, after
# rclpy.init: a Ctrl-C or SIGTERM during the seconds those imports take is then a clean stop.

NAME = 'analyser'
KINDS = ('imu', 'accel', 'car_state')

SPECS = [
    Spec(name='topic', description='acceleration topic', read_only=True, topic=True),
    Spec(name='type', description='message type of the topic', choices=KINDS, read_only=True),
    Spec(
        name='reliability',
        description='QoS reliability of the acceleration subscription',
        choices=RELIABILITY,
        read_only=True,
    ),
    Spec(
        name='depth',
        description='keep-last depth of the acceleration subscription',
        unit='messages',
        low=10,
        high=10_000_000,
        read_only=True,
    ),
    Spec(
        name='intake_limit',
        description='messages held between intake and analysis before new ones are dropped and counted',
        unit='messages',
        low=1000,
        high=100_000_000,
        read_only=True,
    ),
    Spec(
        name='sound_topic',
        description='std_msgs/Float64 sound level topic [dB(A)]; empty: none',
        read_only=True,
        topic=True,
    ),
    Spec(
        name='sample_rate',
        description='nominal sample rate; 0: from the first stamps',
        unit='Hz',
        low=0.0,
        high=100000.0,
        read_only=True,
    ),
    Spec(
        name='boundary_mode',
        description='how boundaries 1 and 2 are placed',
        choices=('velocity_plateau', 'jerk', 'distance'),
        read_only=True,
    ),
    Spec(
        name='plateau_fraction',
        description='plateau level as a fraction of v_max',
        unit='1',
        low=0.5,
        high=0.999,
        read_only=True,
    ),
    Spec(name='limit_preset', description='limit preset name for verdicts; empty: none', read_only=True),
    Spec(
        name='timeout',
        description='silence that ends a run and starts detection afresh',
        unit='s',
        low=0.05,
        high=3600.0,
        read_only=True,
    ),
    Spec(
        name='still_time',
        description='stillness that ends a run',
        unit='s',
        low=0.01,
        high=60.0,
        read_only=True,
    ),
    Spec(
        name='rest_std',
        description='largest z standard deviation and trend of a still window',
        unit='m/s^2',
        low=1e-6,
        high=1.0,
        read_only=True,
    ),
    Spec(
        name='settle_time',
        description='stillness needed right before a run for it to be complete',
        unit='s',
        low=0.0,
        high=60.0,
        read_only=True,
    ),
    Spec(
        name='confirm_rest_time',
        description='stillness that proves rest after a mid-trip start',
        unit='s',
        low=1.0,
        high=3600.0,
        read_only=True,
    ),
    Spec(
        name='jump_time',
        description='step between stamps that is a time jump',
        unit='s',
        low=0.01,
        high=3600.0,
        read_only=True,
    ),
    Spec(
        name='max_speed',
        description='speed beyond which the rest level was wrong',
        unit='m/s',
        low=0.5,
        high=1000.0,
        read_only=True,
    ),
    Spec(
        name='live_window',
        description='window of the live peak-to-peak value',
        unit='s',
        low=0.1,
        high=60.0,
        read_only=True,
    ),
    Spec(
        name='live_rate',
        description='publish rate of the live value',
        unit='Hz',
        low=0.1,
        high=100.0,
        read_only=True,
    ),
    Spec(name='axes', description='source axes for X, Y, Z with signs, e.g. -y,x,z', read_only=True),
    Spec(
        name='bag_timeout',
        description='time budget of one ~/analyse_bag request',
        unit='s',
        low=1.0,
        high=86400.0,
        read_only=True,
    ),
    Spec(
        name='diagnose',
        description='also publish hsehv_msgs/RideDiagnostics per run on ride_diagnostics (docs/diagnosis.md)',
        read_only=True,
    ),
    Spec(
        name='guide_state_topic',
        description='hsehv_msgs/CarState topic of an active-guide simulator: samples it rode without the '
        "guide controller's answer (force_missing) become a warning of the run; empty: none",
        read_only=True,
    ),
    Spec(
        name='bag_dirs',
        description='directories ~/analyse_bag may read; empty: any',
        kind='str_list',
        read_only=True,
    ),
]

MSG_TYPES = {'imu': Imu, 'accel': AccelStamped, 'car_state': CarState}

DROP_REPORT_S = 5.0
"""Dropped inputs are said at most this often, with their counts since the last line [s]."""
ANALYSIS_JOIN = 0.2
"""Longest wait of a stop for the analysis thread's batch in progress [s]; the thread ends with the
process after that (a stop within 2 s must not wait for a whole run's analysis under load)."""


def to_msg(run: RunResult, source: str | None = None) -> RideQuality:
    """Convert a library result into hsehv_msgs/RideQuality."""
    msg = RideQuality()
    msg.header.stamp = from_ns(round(run.end_stamp * 1e9)) if math.isfinite(run.end_stamp) else from_ns(0)
    msg.source = source or run.source
    msg.topic = run.topic
    msg.run_index = run.index
    msg.boundary_mode = run.boundaries.mode
    msg.boundary_times = [float(t) for t in run.boundaries.times]
    msg.sample_rate = float(run.sample_rate)
    for axis in 'xyz':
        res = run.vibration[axis]
        setattr(
            msg,
            axis,
            AxisVibration(
                axis=axis,
                weighting=res.weighting,
                max_peak_to_peak=float(res.pp.max_pkpk),
                a95_peak_to_peak=float(res.pp.a95),
                n_peak_to_peak=int(res.pp.n),
                max_peak_to_peak_time=float(res.pp.max_time),
            ),
        )
    m = run.motion
    msg.v_max, msg.v95, msg.a_max, msg.a95 = float(m.v_max), float(m.v95), float(m.a_max), float(m.a95)
    msg.d_max, msg.d95, msg.jerk_max = float(m.d_max), float(m.d95), float(m.jerk_max)
    msg.distance, msg.duration = float(m.distance), float(m.duration)
    msg.has_sound = run.sound is not None
    msg.lpa_max = float(run.sound.lpa_max) if run.sound else math.nan
    msg.lpa_eq = float(run.sound.lpa_eq) if run.sound else math.nan
    msg.limit_preset = run.limit_preset
    msg.verdict_names = [v.metric for v in run.verdicts]
    msg.verdict_pass = [bool(v.passed) for v in run.verdicts]
    msg.complete = bool(run.complete)
    msg.samples_expected = int(run.samples_expected)
    msg.samples_missing = int(run.samples_missing)
    msg.samples_dropped = int(run.samples_dropped)
    msg.warnings = list(run.warnings)
    return msg


class _Unserved(CallbackGroup):
    """A callback group no executor runs: its subscription is taken by the intake thread alone."""

    def can_execute(self, entity: object) -> bool:
        return False

    def beginning_execution(self, entity: object) -> bool:
        return False

    def ending_execution(self, entity: object) -> None:
        pass


class RawIntake:
    """Takes every message of a raw subscription on a thread of its own, into a bounded queue."""

    def __init__(self, node: Node, msg_type: type, topic: str, qos: object, *, limit: int) -> None:
        """Create the subscription (on ``node``, so the graph shows it) and start the thread."""
        self.sub = node.create_subscription(
            msg_type, topic, lambda _msg: None, qos, raw=True, callback_group=_Unserved()
        )
        self.context = node.context
        self.limit = limit
        self.lock = threading.Lock()
        self.ready = threading.Event()
        self.inbox: list[bytes] = []
        self.taken = 0
        self.overflow = 0
        self.last_data = time.monotonic()
        self.last_empty = self.last_data
        self._stop = False
        self._wake = GuardCondition(None, None, context=node.context)
        self.error = ''
        self.thread = threading.Thread(target=self._loop, name='analyser-intake', daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        try:
            wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, self.context.handle)
            batch: list[bytes] = []
            while not self._stop:
                wait_set.clear_entities()
                wait_set.add_subscription(self.sub.handle)
                wait_set.add_guard_condition(self._wake.handle)
                wait_set.wait(100_000_000)
                if self._stop:
                    break
                with self.sub.handle:
                    while len(batch) < 65536:
                        got = self.sub.handle.take_message(self.sub.msg_type, True)
                        if got is None:
                            break
                        batch.append(got[0])
                if batch:
                    with self.lock:
                        room = self.limit - len(self.inbox)
                        if room < len(batch):
                            self.overflow += len(batch) - max(room, 0)
                            batch = batch[: max(room, 0)]
                        self.inbox.extend(batch)
                        self.taken += len(batch)
                    batch = []
                    self.last_data = time.monotonic()
                    self.ready.set()
                else:
                    self.last_empty = time.monotonic()
        except Exception as err:  # a take during shutdown, or the context gone
            if not self._stop and rclpy.ok(context=self.context):
                self.error = f'{type(err).__name__}: {err}'
        finally:
            self.ready.set()

    def silence(self) -> float:
        """How long the source has been silent [s]: from the last message taken to the last wait that
        found nothing. A process that was merely starved of CPU finds its backlog at once, so a stall
        of this process is never taken for a silence of the source."""
        return max(0.0, self.last_empty - self.last_data)

    def swap(self) -> tuple[list[bytes], int]:
        """Everything queued so far, and the overflow count since the last swap."""
        with self.lock:
            items, self.inbox = self.inbox, []
            lost, self.overflow = self.overflow, 0
            self.ready.clear()
        return items, lost

    def stop(self) -> None:
        """Stop the thread (bounded: the wait times out every 0.1 s)."""
        self._stop = True
        try:
            self._wake.trigger()
        except Exception:  # the context is already shut down: nothing to wake
            pass
        self.thread.join(2.0)


class Analyser(Node):
    """Live ride-quality analyser."""

    def __init__(self) -> None:
        """Declare and check parameters; start intake, analysis and the bag service."""
        super().__init__(NAME)
        from hsehv_analysis.errors import AnalysisError
        from hsehv_analysis.iso.analysis import AnalysisOptions
        from hsehv_analysis.iso.boundaries import BoundaryOptions
        from hsehv_analysis.iso.limits import get_preset
        from hsehv_analysis.iso.livestream import LiveAnalysis
        from hsehv_analysis.iso.runs import SegmenterOptions
        from hsehv_analysis.recordings.recording import parse_axes

        self.params = p = Parameters(
            self, SPECS, package='hsehv_analysis', config_file='analyser.yaml', node_name=NAME
        )
        try:
            parse_axes(p['axes'])
            if p['limit_preset']:
                get_preset(p['limit_preset'])
            segmenter = SegmenterOptions(
                still_s=p['still_time'],
                rest_std=p['rest_std'],
                settle_s=p['settle_time'],
                confirm_rest_s=p['confirm_rest_time'],
                jump_s=p['jump_time'],
                max_speed=p['max_speed'],
            )
            self.options = AnalysisOptions(
                boundaries=BoundaryOptions(mode=p['boundary_mode'], fraction=p['plateau_fraction']),
                segmenter=segmenter,
                limits=p['limit_preset'] or None,
                keep_traces=bool(p['diagnose']),
            )
        except AnalysisError as err:
            raise ParameterError(one_line(err)) from None
        self.kind = p['type']
        self.topic = self.resolve_topic_name(p['topic'])
        self.has_sound = bool(p['sound_topic'])
        self.live = LiveAnalysis(
            kind=self.kind,
            options=self.options,
            axes=p['axes'],
            sample_rate=p['sample_rate'],
            source=self.topic,
            sound=self.has_sound,
        )
        self.level = math.nan
        self.group = ReentrantCallbackGroup()
        if self.has_sound:
            self.create_subscription(Float64, p['sound_topic'], self.on_sound, 10, callback_group=self.group)
        self.pub = self.create_publisher(RideQuality, 'ride_quality', RESULT_QOS)
        self.live_pub = self.create_publisher(Float64, 'ride_quality/live_y_pkpk', 10)
        self.diagnosis = None
        if p['diagnose']:
            from hsehv_analysis.nodes.diagnostics import DiagnosisPublisher

            self.diagnosis = DiagnosisPublisher(self)  # its own worker: never on the intake or analysis path
        self.create_service(AnalyseBag, '~/analyse_bag', self.on_analyse_bag, callback_group=self.group)
        # active guide: samples without the controller's answer, per trip id not yet reported
        self.guide_missing: dict[int, int] = {}
        self.guide_reported: set[int] = set()
        if p['guide_state_topic']:
            self.create_subscription(
                CarState, p['guide_state_topic'], self.on_guide_state, stream_qos(), callback_group=self.group
            )
        self.bag_busy = threading.Lock()
        from hsehv_analysis.recordings.bagjob import BagWorker

        self.bag_worker: BagWorker = BagWorker(on_start=self._bag_worker_started)
        self.bag_worker.start()  # warm before the first request: it imports the analysis meanwhile
        self.stopping = threading.Event()
        self.runs = 0
        self.get_logger().info(
            f'analysing {self.topic} ({self.kind}, {p["reliability"]}, depth {p["depth"]})'
        )
        self.intake = RawIntake(
            self,
            MSG_TYPES[self.kind],
            p['topic'],
            stream_qos(p['reliability'], depth=p['depth']),
            limit=p['intake_limit'],
        )
        self.worker = threading.Thread(target=self._work, name='analyser-analysis', daemon=True)
        self.worker.start()

    # sound level (executor)

    def on_sound(self, msg: Float64) -> None:
        """Hold the latest sound level [dB(A)]."""
        if math.isfinite(msg.data):
            self.level = float(msg.data)

    def on_guide_state(self, msg: CarState) -> None:
        """Count the samples the active guide rode without its controller's answer, per trip."""
        if msg.trip_id not in self.guide_reported:
            self.guide_missing[msg.trip_id] = self.guide_missing.get(msg.trip_id, 0) + int(msg.force_missing)

    # analysis thread

    def _work(self) -> None:
        log = self.get_logger()
        timeout = float(self.params['timeout'])
        live_period = 1.0 / float(self.params['live_rate'])
        next_live = time.monotonic() + live_period
        next_drops = time.monotonic()
        while not self.stopping.is_set():
            self.intake.ready.wait(0.05)
            raws, lost = self.intake.swap()
            now = time.monotonic()
            try:
                if lost:
                    self.live.lost(lost)
                    log.warning(
                        f'intake queue full: {lost} messages dropped ({self.live.overflow} so far)',
                        throttle_duration_sec=5.0,
                    )
                if raws:
                    self._completed(self.live.feed(raws, self.level))
                elif self.live.active and self.intake.silence() > timeout:
                    log.info(f'no samples for {timeout:g} s: ending the run, detection starts afresh')
                    self._completed(self.live.idle())
                for line in self.live.take_notices():
                    log.warning(line)
                if now >= next_drops:
                    line = self.live.drop_report()
                    if line:
                        log.warning(line)
                        next_drops = now + DROP_REPORT_S
                if now >= next_live:
                    next_live = now + live_period
                    pp = self.live.live_pkpk(float(self.params['live_window']))
                    if math.isfinite(pp):
                        self.live_pub.publish(Float64(data=float(pp)))
            except Exception as err:  # the analysis thread must survive any bad batch
                if self.stopping.is_set() or not rclpy.ok(context=self.context):
                    break  # stopping: the publishers went with the context
                log.error(f'analysis of a batch failed: {type(err).__name__}: {err}')
        if self.intake.error:
            log.error(f'intake stopped: {self.intake.error}')

    def _completed(self, runs: list[RunResult]) -> None:
        """Publish finished runs (the one place where a run leaves the node: hook further outputs here)."""
        for result in runs:
            out = to_msg(result)
            trips, self.guide_missing = self.guide_missing, {}
            self.guide_reported.update(trips)  # blocks of these trips that come later are not counted
            missing = sum(trips.values())
            if missing:
                out.warnings.append(
                    f'active guide: at least {missing} samples of this trip got no answer from the guide '
                    'controller (zero force held; the car rode passive there): not the active ride'
                )
            publish_waiting(self.pub, out, node=self)
            if self.diagnosis is not None:
                self.diagnosis.submit(result)
            self.runs += 1
            self.get_logger().info(
                f'run {result.index}: y max pk-pk {result.vibration["y"].pp.max_pkpk:.4f} m/s^2, '
                f'v_max {result.motion.v_max:.3f} m/s; {result.samples_expected} samples expected, '
                f'{result.samples_missing} missing, {result.samples_dropped} dropped; '
                f'{"complete" if result.complete else "INCOMPLETE"}'
            )

    # bag service (executor, reentrant group)

    def _bag_worker_started(self, pid: int, starts: int) -> None:
        self.get_logger().info(f'bag worker started (pid {pid}, {starts} started so far)')

    def on_analyse_bag(self, req: AnalyseBag.Request, resp: AnalyseBag.Response) -> AnalyseBag.Response:
        """Analyse a bag in the warm worker process within bag_timeout; one request at a time; never raise."""
        from hsehv_analysis.recordings.bagjob import safe_message

        if not self.bag_busy.acquire(blocking=False):
            resp.success = False
            resp.message = 'busy: another analyse_bag request is running (one at a time); try again later'
            return resp
        try:
            self._analyse_bag(req, resp)
        except Exception as err:  # the service must always answer
            resp.success = False
            resp.message = safe_message(err)
        finally:
            self.bag_busy.release()
        return resp

    def _analyse_bag(self, req: AnalyseBag.Request, resp: AnalyseBag.Response) -> None:
        from hsehv_analysis.iso.limits import load_presets
        from hsehv_analysis.recordings.bagjob import (
            BagRefused,
            BagRequest,
            BagTimeout,
            check_bag_entries,
            safe_message,
        )

        try:
            path = check_readable(req.path, allowed_dirs=list(self.params['bag_dirs']), directories=True)
            check_bag_entries(path)
        except (PathRefused, BagRefused) as err:
            resp.success, resp.message = False, one_line(err)
            return
        if path.is_dir():  # a folder that is no bag is refused here, as the worker would (no file read)
            from hsehv_analysis.errors import AnalysisError
            from hsehv_analysis.recordings.sources import detect_format

            try:
                detect_format(path)
            except AnalysisError as err:
                resp.success, resp.message = False, safe_message(err)
                return
        mode = req.boundary_mode or self.options.boundaries.mode
        if mode not in ('velocity_plateau', 'jerk', 'distance'):
            resp.success, resp.message = False, 'boundary_mode must be velocity_plateau, jerk or distance'
            return
        if req.limit_preset and req.limit_preset not in load_presets():
            # names only: a path would let a peer make the node read (and quote) any file
            resp.success = False
            resp.message = f'unknown limit preset; known: {", ".join(sorted(load_presets()))}'
            return
        request = BagRequest(
            path=str(path),
            topic=req.topic,
            sound_topic=req.sound_topic,
            boundary_mode=mode,
            plateau_fraction=self.options.boundaries.fraction,
            limit_preset=req.limit_preset,
            segmenter=self.options.segmenter,
        )
        if self.stopping.is_set():
            resp.success, resp.message = False, 'the analyser is shutting down'
            return
        worker = self.bag_worker
        try:
            reply = worker.run(request, float(self.params['bag_timeout']), stop=self.stopping)
        except BagTimeout as err:
            self.get_logger().info(f'bag worker pid {worker.served_by} killed: over the time budget')
            resp.success, resp.message = False, str(err)
            return
        self.get_logger().info(f'bag request served by worker pid {worker.served_by}')
        resp.runs = [to_msg(r, req.path) for r in reply.runs]
        resp.success = reply.success
        resp.message = reply.message

    # stop

    def close(self) -> None:
        """Stop intake, analysis and a bag job; bounded (called once by hsehv_ros.entry.run)."""
        self.stopping.set()
        self.bag_worker.close()
        trace('bag worker ended')
        self.intake.stop()
        trace('intake stopped')
        # not waited for: a batch in progress may take seconds under load, and a stopped analyser
        # publishes nothing more (its publishers go with the node); the thread ends with the process
        self.worker.join(ANALYSIS_JOIN)
        trace('analysis stopped')
        if self.diagnosis is not None:  # queued diagnoses are dropped: a stop is bounded
            self.diagnosis.pool.shutdown(wait=False, cancel_futures=True)
        # on stderr, not the logger: the context (and with it /rosout) may be gone already
        print(
            f'{NAME}: stopped; {self.intake.taken} messages taken, {self.live.dropped} dropped, '
            f'{self.live.samples} samples analysed, {self.runs} runs reported',
            file=sys.stderr,
            flush=True,
        )


def _build() -> Analyser:
    """The node; a stop signal during its construction (the context shut down under it) is a clean stop."""
    try:
        return Analyser()
    except Exception:
        if not rclpy.ok():
            raise KeyboardInterrupt from None
        raise


def main(args: list[str] | None = None) -> None:
    """Run the analyser until Ctrl-C or SIGTERM (exit 0); exit 2 with one line on bad parameters."""
    from hsehv_analysis.errors import AnalysisError  # light: no numpy

    # until rclpy.init installs its handlers, SIGTERM stops as Ctrl-C does (a clean exit 0)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    code = run(
        _build,
        name=NAME,
        args=args,
        executor_factory=lambda: MultiThreadedExecutor(num_threads=3),
        startup_errors=(AnalysisError,),
    )
    # stopped: a further signal during the interpreter's and DDS's own teardown must not turn the
    # clean exit into a kill
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    sys.exit(code)


if __name__ == '__main__':
    main()
