"""hsehv_msgs/RideDiagnostics from a library diagnosis (:mod:`hsehv_analysis.diagnosis.diagnose`).

The analyser publishes one per finished run on ``ride_diagnostics`` when its parameter
``diagnose`` is true: the run is diagnosed by the same :func:`~hsehv_analysis.diagnosis.diagnose.diagnose_run`
as for files, so live and recorded diagnoses agree. SI units (m/s^2, not mg). The diagnosis (its
modal fit takes seconds) runs on a worker thread of its own, one run after the other, so that it
never holds up the node's intake of samples.
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor

from hsehv_msgs.msg import RideDiagnostics

from hsehv_analysis.diagnosis.diagnose import DiagnosisOptions, RunDiagnostics, diagnose_run
from hsehv_analysis.iso.analysis import RunResult
from hsehv_ros.publishing import publish_waiting
from hsehv_ros.qos import RESULT_QOS
from hsehv_ros.stamps import from_ns


def to_diagnostics_msg(d: RunDiagnostics, source: str | None = None) -> RideDiagnostics:
    """Convert a run's diagnosis into hsehv_msgs/RideDiagnostics."""
    msg = RideDiagnostics()
    msg.header.stamp = from_ns(round(d.end_stamp * 1e9)) if math.isfinite(d.end_stamp) else from_ns(0)
    msg.source = source or d.source
    msg.run_index = int(d.index)
    msg.direction = int(d.direction)
    for axis, spectrum in d.spectrum.items():
        for p in spectrum.peaks:
            msg.peak_axis.append(axis)
            msg.peak_frequency.append(float(p.f_hz))
            msg.peak_amplitude.append(float(p.amplitude))
    for e in d.events:
        msg.event_axis.append(e.axis)
        msg.event_time.append(float(e.t_s))
        msg.event_height.append(float(e.height_m))
        msg.event_peak_to_peak.append(float(e.pkpk))
    for m in d.modes:
        msg.mode_axis.append(m.axis)
        msg.mode_frequency.append(float(m.f_hz))
        msg.mode_damping.append(float(m.zeta))
        msg.mode_frequency_uncertainty.append(float(m.f_std_hz))
        msg.mode_damping_uncertainty.append(float(m.zeta_std))
    for j in d.jolts:
        msg.jolt_axis.append(j.axis)
        msg.jolt_time.append(float(j.t_s))
        msg.jolt_height.append(float(j.height_m))
        msg.jolt_amplitude.append(float(j.amplitude))
    msg.heights_reliable = bool(d.heights_reliable)
    msg.warnings = list(d.warnings)
    return msg


def diagnose_to_msg(run: RunResult, options: DiagnosisOptions | None = None) -> RideDiagnostics:
    """Diagnose an analysed run (with traces) and convert it; the traces are dropped afterwards."""
    try:
        return to_diagnostics_msg(diagnose_run(run, options))
    finally:
        run.traces = None


class DiagnosisPublisher:
    """Diagnoses finished runs on a worker thread and publishes RideDiagnostics on ``topic``."""

    def __init__(
        self, node, topic: str = 'ride_diagnostics', options: DiagnosisOptions | None = None
    ) -> None:
        """Create the publisher (the result QoS: reliable, keep-last 10, transient-local) and the worker."""
        self.node = node
        self.options = options or DiagnosisOptions()
        self.pub = node.create_publisher(RideDiagnostics, topic, RESULT_QOS)
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix='diagnosis')
        self.lock = threading.Lock()
        self.published = 0
        self.failed = 0

    def submit(self, run: RunResult, source: str | None = None) -> None:
        """Diagnose ``run`` (analysed with traces) and publish the result; never raises."""
        self.pool.submit(self._work, run, source)

    def _work(self, run: RunResult, source: str | None) -> None:
        try:
            msg = diagnose_to_msg(run, self.options)
            if source:
                msg.source = source
            publish_waiting(self.pub, msg, node=self.node)
            with self.lock:
                self.published += 1
        except Exception as err:  # a failed diagnosis is logged, the node keeps running
            with self.lock:
                self.failed += 1
            self.node.get_logger().error(f'run {run.index} not diagnosed: {type(err).__name__}: {err}')

    def close(self) -> None:
        """Finish the queued diagnoses, then stop the worker."""
        self.pool.shutdown(wait=True, cancel_futures=False)


__all__ = ['DiagnosisPublisher', 'diagnose_to_msg', 'to_diagnostics_msg']
