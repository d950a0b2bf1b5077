recorder:
  ros__parameters:
    topics: ["car/imu"]        # topics to record (any type; raw CDR)
    output: ""                 # bag folder; empty: recording_<UTC time> in the working directory
    storage: "mcap"            # mcap or sqlite3
    flush_every: 1             # messages per flush of the storage (1: every message is on disk at once)
