"""MCAP recording in the rosbag2 layout: writer, reader, replay (see ``docs/recording.md``).

Modules
-------
msgdefs     Definitions and RIHS01 type hashes from ``rosbags``' type store; message classes.
qos         QoS profiles as rosbag2 stores them.
bag_writer  :class:`BagWriter`: ``DIR/<DIR>.mcap`` + ``metadata.yaml`` through ``rosbags.rosbag2.Writer``,
            with flush (crash survival), refused-write handling and flat index memory.
index_spool Chunk indexes of the file being written, in a temporary file until close.
bag_reader  :class:`BagReader`: topics, counts, messages in log-time order; truncated files.
replay      Republish a bag on its topics with ``/clock`` (like ``ros2 bag play --clock``).
topics      :data:`DEFAULT_TOPICS`: what the recorder node records by default.

Importing this package does not import rclpy (only deserialisation, replay and the node do).
"""

from .bag_reader import BagMessage, BagReader, TopicInfo, bag_info
from .bag_writer import BagWriter
from .errors import BagError, BagExistsError, TruncatedBagWarning
from .topics import DEFAULT_TOPICS

__all__ = [
    "DEFAULT_TOPICS",
    "BagError",
    "BagExistsError",
    "BagMessage",
    "BagReader",
    "BagWriter",
    "TopicInfo",
    "TruncatedBagWarning",
    "bag_info",
]
