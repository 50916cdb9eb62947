"""
A rosbags ``Writer`` that writes what rosbag2 (Jazzy) writes where rosbags 0.11.9 differs.

- Each MCAP channel carries ``topic_type_hash`` beside ``offered_qos_profiles``, as
  rosbag2_storage_mcap's ``create_topic`` writes them.
- A topic whose type hash is not known gets an empty one (rosbag2 writes ''; rosbags'
  ``add_connection`` requires a hash, and its readers skip the check of an empty one).
- ``ros_distro`` is the distro the bag was recorded on (``$ROS_DISTRO``, else ``jazzy``,
  the distro the interfaces come from), not 'rosbags', in metadata.yaml and in the copy
  the storage file holds (MCAP 'rosbag2' metadata record, sqlite3 metadata table), so
  ``ros2 bag info`` shows it.

The storage subclasses reach into rosbags internals (``bag_flush.WRITTEN_FOR`` is the
version they were written for; ``test/test_rosbag2_writer.py`` checks the bags they
write with mcap's own reader). Pure: no rclpy.
"""
from io import BytesIO
import os

from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

# rosbags' add_connection needs a hash; this one stands for "unknown" until it is emptied.
_UNKNOWN = 'RIHS01_' + '0' * 64


def ros_distro() -> str:
    """Return the distro name a bag records: $ROS_DISTRO, else 'jazzy'."""
    return os.environ.get('ROS_DISTRO') or 'jazzy'


def _with_distro(metadata: str) -> str:
    """Return the YAML text of the bag's metadata with rosbags' distro name replaced."""
    return metadata.replace('ros_distro: rosbags', f'ros_distro: {ros_distro()}')


def _hash_known(connection):
    """Return ``connection`` with an empty hash where it stands for an unknown one."""
    return connection._replace(digest='') if connection.digest == _UNKNOWN else connection


class _DistroName:
    """Storage mixin: the distro name in the metadata the storage file keeps."""

    def close(self, version: int, metadata: str) -> None:
        """Close with the distro name in the stored metadata."""
        super().close(version, _with_distro(metadata))


class _McapStorage(_DistroName, McapWriter):
    """rosbags' MCAP storage with rosbag2's channel metadata and distro name."""

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        """Write the channel with ``offered_qos_profiles`` and ``topic_type_hash``."""
        metadata = BytesIO()
        for key, value in (('offered_qos_profiles', offered_qos_profiles),
                           ('topic_type_hash', _hash_known(connection).digest)):
            write_string(metadata, key)
            write_string(metadata, value)
        ext: ConnectionExtRosbag2 = connection.ext
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     ext.serialization_format, metadata.getvalue()))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)


class _Sqlite3Storage(_DistroName, Sqlite3Writer):
    """rosbags' sqlite3 storage with empty unknown hashes and the distro name."""

    def add_msgtype(self, connection) -> None:
        """Store the type's definition, an unknown hash empty."""
        super().add_msgtype(_hash_known(connection))

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        """Store the topic, an unknown hash empty."""
        super().add_connection(_hash_known(connection), offered_qos_profiles)


class Rosbag2Writer(Writer):
    """``rosbags.rosbag2.Writer``, writing bags as rosbag2 does (module docstring)."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS,
                       StoragePlugin.MCAP: _McapStorage, StoragePlugin.SQLITE3: _Sqlite3Storage}

    def add_connection(self, topic: str, msgtype: str, *, rihs01=None, msgdef=None, **kwargs):
        """
        Add a connection as ``Writer.add_connection``; ``rihs01=''`` with ``msgdef``: hash unknown.

        The connection returned (and recorded in metadata.yaml) has an empty hash then.
        """
        unknown = msgdef is not None and rihs01 == ''
        connection = super().add_connection(topic, msgtype, msgdef=msgdef,
                                            rihs01=_UNKNOWN if unknown else rihs01, **kwargs)
        if unknown:
            connection = connection._replace(digest='')
            self.connections[-1] = connection
        return connection

    def close(self) -> None:
        """Close as ``Writer.close``, with the distro name in metadata.yaml."""
        super().close()
        tmp = self.metapath.with_suffix('.yaml.tmp')
        tmp.write_text(_with_distro(self.metapath.read_text('utf8')), 'utf8')
        tmp.replace(self.metapath)
