# A guide-system design and its objectives.
float64 k                     # guide-shoe stiffness [N/m]
float64 c                     # guide-shoe damping [N s/m]
float64 shoe_distance         # distance L between upper and lower shoes [m]
float64 d1                    # peak-to-peak horizontal acceleration objective [m/s^2]
float64 d2                    # minus the first natural frequency [Hz]
float64 d3                    # minus the second natural frequency [Hz]
