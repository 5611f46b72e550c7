"""File input/output without ROS: rosbag2 files through rosbags, YAML configuration."""
