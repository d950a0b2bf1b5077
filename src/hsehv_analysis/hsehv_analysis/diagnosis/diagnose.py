"""Diagnosis of lift runs: what shakes, at which frequency, where in the hoistway, and why.

ROS-free; works on an analysed run (:class:`~hsehv_analysis.iso.analysis.RunResult` with traces, so
analyse with ``keep_traces=True``). Per run, :func:`diagnose_run` gives

``spectrum``
    Welch PSD of the unweighted x, y, z acceleration between boundaries 1 and 2 (Hann segments,
    50 % overlap) and its five strongest peaks. A peak's amplitude is that of the sine that carries
    the power of the peak's main lobe (the peak bin +- 2 bins): exact for a tone, the amplitude in a
    five-bin band for a resonance.
``events``
    Every peak-to-peak value (two consecutive half-cycles, as ISO 18738-1 counts them, found by
    :func:`hsehv_analysis.iso.vibration.half_cycle_peaks`) of the Wd/Wk-weighted signal between
    boundaries 1 and 2 at or above a threshold (default 50 % of the axis's max pk-pk), with its
    time, the car's position and the value. The time is that of the later half-cycle's peak, as
    for the run's max pk-pk.
``jolts``
    Short transients (a guide shoe crossing a rail step, a roller hitting a bracket): peaks of the
    unweighted acceleration, high-passed zero-phase above the car's modes (default 10 Hz), at or
    above ``jolt_snr`` robust standard deviations (1.4826 x median absolute value over boundaries
    0-3). Zero-phase filtering does not delay them, so they locate their cause to the sample.
``modes``
    Horizontal modes of the car from the ride alone: see :mod:`hsehv_analysis.diagnosis.modal`.

Heights are the car's position along the hoistway from the run's start floor (boundary 0), + up,
from the vertical velocity the analysis integrated (:mod:`hsehv_analysis.iso.kinematics`). Runs of
one lift (one file or several, up and down) are put into one hoistway frame by
:func:`diagnose_lift`, which marks what occurs at the same height in both directions as rail
induced and the rest as car/drive related.

Where a part cannot be estimated (region too short, sample rate too low, no rest at the end for
heights), it says so in ``warnings`` and gives no number.

This module is the public entry kept for its callers (``python -m hsehv_analysis``, fleet, the
diagnostics node, bench and tests): it defines nothing and re-exports what the diagnosis offers from
the modules that hold each job: :mod:`~hsehv_analysis.diagnosis.options` (options, command-line
arguments), :mod:`~hsehv_analysis.diagnosis.run` (one run), :mod:`~hsehv_analysis.diagnosis.lift`
(across runs), :mod:`~hsehv_analysis.diagnosis.text` (the text summary),
:mod:`~hsehv_analysis.diagnosis.serialise` (JSON) and :mod:`~hsehv_analysis.diagnosis.files`
(analysed files and their figures).
"""

from __future__ import annotations

from hsehv_analysis.diagnosis.files import diagnose_file, finish_diagnosis
from hsehv_analysis.diagnosis.lift import Joint, LiftDiagnostics, RailEvent, diagnose_lift
from hsehv_analysis.diagnosis.modal import Mode
from hsehv_analysis.diagnosis.options import (
    AXES,
    DiagnosisOptions,
    add_diagnosis_arguments,
    diagnosis_options,
    parse_floats,
    parse_threshold,
)
from hsehv_analysis.diagnosis.run import (
    AxisSpectrum,
    Event,
    Jolt,
    RunDiagnostics,
    SpectrumPeak,
    diagnose_run,
    event_min_snr,
)
from hsehv_analysis.diagnosis.serialise import lift_diagnostics_to_dict, run_diagnostics_to_dict
from hsehv_analysis.diagnosis.text import diagnosis_text

__all__ = [
    'AXES',
    'AxisSpectrum',
    'DiagnosisOptions',
    'Event',
    'Joint',
    'Jolt',
    'LiftDiagnostics',
    'Mode',
    'RailEvent',
    'RunDiagnostics',
    'SpectrumPeak',
    'add_diagnosis_arguments',
    'diagnose_file',
    'diagnose_lift',
    'diagnose_run',
    'diagnosis_options',
    'diagnosis_text',
    'event_min_snr',
    'finish_diagnosis',
    'lift_diagnostics_to_dict',
    'parse_floats',
    'parse_threshold',
    'run_diagnostics_to_dict',
]
