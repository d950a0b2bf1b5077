"""ISO 18738-1 ride quality: weightings, vibration and motion statistics, run detection, boundaries,
the per-run analysis, the live stream core and the reports."""
