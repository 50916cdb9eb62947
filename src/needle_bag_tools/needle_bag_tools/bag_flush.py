"""
Flushing an open rosbags Writer, so that a killed recorder leaves its messages in the file.

rosbags' rosbag2 ``Writer`` has no public flush: its MCAP storage holds the open
chunk in memory until the chunk reaches 1 MiB or the bag is closed, and its
sqlite3 storage commits only at close. ``flush`` therefore reaches into the
storage objects of rosbags 0.11.9 (the version ``ros2_ws/requirements.txt``
pins); they are not rosbags' API and may change with any release, so a
changed internal is reported by name (``test/test_bag_flush.py`` checks this
on the installed rosbags). Pure: no rclpy.
"""
from importlib.metadata import version
import os

from rosbags.rosbag2 import StoragePlugin

WRITTEN_FOR = '0.11.9'


def flush(writer, fsync: bool = False) -> None:
    """
    Put every message written so far into the bag's file, where a SIGKILL cannot take it.

    MCAP: close the open chunk (if it holds a message) and hand the file's buffer to
    the OS; with FSYNC also to the disk. sqlite3: commit. A closed writer is left alone.
    Raises RuntimeError naming the missing attribute when rosbags' internals changed.
    """
    storage = writer.storage
    if storage is None:
        return
    try:
        if writer.storage_plugin == StoragePlugin.MCAP:
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
            if fsync:
                os.fsync(storage.bio.fileno())
        else:
            storage.conn.commit()
    except AttributeError as exc:
        raise RuntimeError(
            f'rosbags {version("rosbags")}: bag_flush.flush uses the storage internals of '
            f'rosbags {WRITTEN_FOR}, and {exc}') from exc
