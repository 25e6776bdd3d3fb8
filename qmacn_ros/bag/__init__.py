"""rosbag2 (MCAP) recording, reading, analysis and playback timeline, without rclpy.

* :mod:`.typestore`  message definitions (qmacn_msgs from ``msg_defs/msg/*.msg`` plus ROS 2 Jazzy's)
* :mod:`.mcap`       a minimal MCAP file writer with explicit flushes (chunk per flush)
* :mod:`.writer`     :class:`BagWriter`: a rosbag2 directory (format 9), split by size or duration
* :mod:`.salvage`    a tolerant MCAP scanner for files a killed recorder left without a footer
* :mod:`.reader`     :func:`read_bag`: rosbags first, the salvage scanner when that fails
* :mod:`.repair`     rewrite the readable part of a damaged bag as a closed one
* :mod:`.metrics`    per-episode metrics rebuilt from recorded messages
* :mod:`.analyze`    ``qmacn-analyze BAG --out DIR``
* :mod:`.timeline`   the playback schedule used by ``qmacn-play``
* :mod:`.cdr`        ``(episode, step)`` read from a raw message (the recorder's progress)
"""
