"""archie_bags: rosbag2 recording, replay and bag info for the Archie suite (rosbags; mcap and sqlite3)."""
