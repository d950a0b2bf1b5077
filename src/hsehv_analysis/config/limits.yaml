# Ride-quality limit presets. ISO 18738-1 sets NO limits: a verdict exists only when the user
# picks a preset (CLI --limits, node parameter limit_preset). Each limit applies "metric <= value".
# Metric names: x|y|z.max_peak_to_peak, x|y|z.a95_peak_to_peak [m/s^2 or mg], lpa_max, lpa_eq [dB(A)],
# a_max, d_max [m/s^2], jerk_max [m/s^3], v_max [m/s]. Units per limit: m/s^2 (default), mg, dBA.
presets:
  oem_app:
    description: One OEM field app (X, Y 10 mg, Z 15 mg, sound 50 dB(A), applied to max pk-pk).
    verified: true
    limits:
      x.max_peak_to_peak: {value: 10.0, unit: mg}
      y.max_peak_to_peak: {value: 10.0, unit: mg}
      z.max_peak_to_peak: {value: 15.0, unit: mg}
      lpa_max: {value: 50.0, unit: dBA}
  gb_t_10058:
    description: GB/T 10058 lift technical conditions, quoted from memory - UNVERIFIED.
    verified: false
    limits:
      x.max_peak_to_peak: {value: 0.20, unit: m/s^2}
      y.max_peak_to_peak: {value: 0.20, unit: m/s^2}
      x.a95_peak_to_peak: {value: 0.15, unit: m/s^2}
      y.a95_peak_to_peak: {value: 0.15, unit: m/s^2}
      z.max_peak_to_peak: {value: 0.30, unit: m/s^2}
      z.a95_peak_to_peak: {value: 0.20, unit: m/s^2}
  paper:
    description: The hsehv paper's horizontal limit, 25 cm/s^2 (0.25 m/s^2) on max pk-pk.
    verified: true
    limits:
      x.max_peak_to_peak: {value: 0.25, unit: m/s^2}
      y.max_peak_to_peak: {value: 0.25, unit: m/s^2}
