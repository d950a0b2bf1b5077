"""Recordings in and out: readers of every supported format (rosbag2, ROS 1, EVIMP1, phone apps, CSV),
the bag writer, the message types and CDR codec, and the bag job behind ~/analyse_bag."""
