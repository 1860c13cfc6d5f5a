"""rosbag2-compatible MCAP recorder, player and a fast numpy reader."""
