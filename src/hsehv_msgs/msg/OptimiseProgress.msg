# Progress of a running optimisation: one message at every phase change, and within a phase at most
# one per 0.1 s (10 per second; a generation in between is not reported, the next message carries it).
std_msgs/Header header        # wall-clock time of the report
string phase                  # sampling, fitting, searching, verifying, done, cancelled or failed
uint32 generation             # current generation (0 outside the search)
uint32 generations            # total generations of the search
uint64 evaluations            # objective evaluations of the search so far (after it: its total) [1]
float64 hypervolume           # hypervolume of the current front against the run's reference point (after the search: the final front's) [m/s^2 Hz]
float64 elapsed               # wall time since the request was accepted [s]
