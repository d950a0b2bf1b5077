recorder:
  ros__parameters:
    topics: ["car/imu"]        # topics to record (any type; raw CDR)
    output: ""                 # bag folder; empty: recording_<local time> in the working directory
    storage: "mcap"            # mcap or sqlite3
    reliability: "reliable"    # reliable (keep-last 10000) or best_effort
