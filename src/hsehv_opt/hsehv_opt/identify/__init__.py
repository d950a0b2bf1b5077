"""Identify the car's guide system and the rail from a recorded ride (output-only, ROS-free).

Given the car's mass ``m``, inertia ``J`` and shoe positions ``l1``, ``l2`` (known from drawings),
a recording of one or more runs (bag, EVA-625 export or CSV, read by hsehv_analysis) gives:

1. the constant-speed region of every run (ISO 18738-1 boundaries 1-2) and its speed (the
   integrated vertical acceleration);
2. the Welch PSD of the side-to-side acceleration there, and the sensor noise floor from the
   samples at rest;
3. output-only modes: the two strongest resonance peaks with half-power damping, and from them
   ``k`` and ``c`` through the coupled eigenproblem (``f_i = g_i sqrt(k)`` with ``g_i`` the
   coupled eigenfrequencies at unit stiffness; ``zeta_i = c omega_i / (2 k)`` because C = (c/k) K);
4. the refined ``k``, ``c`` and the rail PSD, fitted together: the model's acceleration PSD
   ``2 |H(f; k, c)|^2 S_n(f / v) / v + noise`` (:mod:`hsehv_sim.response`; its poles are the
   coupled modes) smeared by the Welch window, against the measured PSD of every run (Whittle
   likelihood), with ``log S_n`` a polynomial in ``log n``; started from step 3 and from a
   coarse grid, so that the coloured rail input and the shoe lead/lag notches do not bias the
   modes as they bias the peaks;
5. the rail irregularity spectrum seen by the shoes, ``S_n(n) = v (P(f) - noise) / (2 |H(f)|^2)``
   at ``n = f / v``, where the transfer function is not in a notch and the signal is above the noise;
6. ``fit``: the identified car simulated under rails drawn from that PSD (several seeds) against
   the measured spectrum, as the R^2 of the log spectra and the rms difference in dB.

Assumptions: a linear 2-DOF car (the simulator's model), shoe stiffness and damping equal at the
four shoes, both rails statistically alike and independent, constant speed between boundaries 1
and 2, white sensor noise. A result that cannot be trusted has ``trusted = False`` and says why.

Modules, one step each: :mod:`.result` (options and the result), :mod:`.spectra` (steps 1-2),
:mod:`.model` (the PSD model and the output-only modes of step 3), :mod:`.fit` (steps 3-6).
"""

from hsehv_opt.identify.fit import identify
from hsehv_opt.identify.model import output_only_modes, stiffness_from_modes
from hsehv_opt.identify.result import N_REF, Identification, IdentificationError, IdentifyOptions, RunSpectrum
from hsehv_opt.identify.spectra import load_recording, run_spectra

__all__ = [
    'N_REF',
    'Identification',
    'IdentificationError',
    'IdentifyOptions',
    'RunSpectrum',
    'identify',
    'load_recording',
    'output_only_modes',
    'run_spectra',
    'stiffness_from_modes',
]
