# ISO 18738-1 vibration metrics of one axis, weighted (Wd for x/y, Wk for z), between boundaries 1 and 2.
string axis                   # "x", "y" or "z"
string weighting              # "Wd", "Wk" or "none"
float64 max_peak_to_peak      # maximum zero-crossing peak-to-peak value [m/s^2] (NaN if not computable)
float64 a95_peak_to_peak      # A95 peak-to-peak value (95th percentile, nearest rank) [m/s^2]
uint32 n_peak_to_peak         # number N of peak-to-peak values the statistics use [1]
float64 max_peak_to_peak_time # time of the maximum peak-to-peak value from the run start [s]
