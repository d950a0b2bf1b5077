"""Recordings in and out, one job per module.

- ``detect``: which format a path holds, decided once; ``sources``: the streams of any input;
  ``options``: the reader options;
- readers: ``bagreader`` (rosbag2, ROS 1, crashed bags), ``eva`` (EVIMP1), ``phone`` (phone-app
  exports), ``csvfile`` (CSV), on ``textio`` (delimited text in chunks); ``recording``: the container;
- bags: ``typestore`` (message types), ``cdr`` (numpy batch decoding), ``bagwriter`` (writing);
- ``files``: the analysis of one input path; ``bagjob``: the child process behind ~/analyse_bag;
- ``synthetic``, ``simride``: synthetic trips and simulated rides as recordings.
"""
