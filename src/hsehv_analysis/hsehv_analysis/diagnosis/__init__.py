"""Diagnosis of a ride: spectrum peaks, events and jolts by height, output-only modes, the plots."""
