"""The run's bag: an MCAP file (``run.mcap``) of every message the graph's topics carried, the
way ``ros2 bag record -s mcap`` would store it, so Foxglove, ``ros2 bag`` and the ``mcap`` CLI
open it.

Free of rclpy: :class:`BagWriter` takes already serialized CDR bytes (a raw subscription's
message) and a type name such as ``sensor_msgs/msg/LaserScan``. Layout of the file:

* profile ``ros2``; chunked, each chunk compressed with zstd (``mcap`` depends on
  ``zstandard`` itself, so this costs no extra dependency);
* one schema per message type, encoding ``ros2msg``, data the full message definition as
  rosbag2 writes it: the type's ``.msg`` text, then for each type it uses (found by parsing the
  field types, recursively) a line of 80 ``=``, ``MSG: pkg/Type`` and that type's text. The
  ``.msg`` files come from the installed packages (ament index, else this interpreter's prefix);
* one channel per topic, message encoding ``cdr``; log and publish times in nanoseconds.

The file is written as it goes: each chunk (about 1 MiB of messages) reaches the disk when it is
complete. :meth:`BagWriter.close` writes the last chunk and the summary; a file whose writer
never closed (a killed run) has no summary or footer, and ``mcap``'s non-seeking reader
(:func:`read_unfinished`) still reads every chunk written before that.

``/tf`` is synthesized from the odometry (:func:`odometry_pose`, :func:`tf_message_cdr`):
``tf2_msgs`` is not installed in this project, so its definition and its encoding live here.
"""
import os
import struct
import sys

DELIMITER = '=' * 80
PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring'))
TF_TYPE = 'tf2_msgs/msg/TFMessage'
# Not installed (tf2_msgs): its one message, as tf2_msgs/msg/TFMessage.msg defines it.
BUILTIN_DEFINITIONS = {
    'tf2_msgs/TFMessage': 'geometry_msgs/TransformStamped[] transforms\n',
}
CHUNK_SIZE = 1024 * 1024


def _short(type_name):
    """'pkg/msg/Type' or 'pkg/Type' -> 'pkg/Type'."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return '%s/%s' % (parts[0], parts[2])
    if len(parts) == 2:
        return type_name
    raise ValueError('not a message type name: %r' % type_name)


def _share_directories(package):
    """Where ``package``'s share directory may be: the ament index first, then this
    interpreter's prefix (a pip install of the ROS 2 wheels, with no AMENT_PREFIX_PATH set)."""
    found = []
    try:
        from ament_index_python.packages import get_package_share_directory
        found.append(get_package_share_directory(package))
    except (ImportError, LookupError, ValueError, OSError):    # OSError: no AMENT_PREFIX_PATH
        pass
    found.append(os.path.join(sys.prefix, 'share', package))
    return found


def msg_text(type_name):
    """The ``.msg`` text of one type ('pkg/Type' or 'pkg/msg/Type'); LookupError if absent."""
    short = _short(type_name)
    if short in BUILTIN_DEFINITIONS:
        return BUILTIN_DEFINITIONS[short]
    package, name = short.split('/')
    for share in _share_directories(package):
        path = os.path.join(share, 'msg', name + '.msg')
        if os.path.isfile(path):
            with open(path) as f:
                return f.read()
    raise LookupError('no definition of %s (msg/%s.msg in the share directory of %s)'
                      % (short, name, package))


def field_types(text, package):
    """The message types ('pkg/Type') a ``.msg`` text's fields use, in order, once each."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        words = line.split()
        if len(words) < 2 or '=' in words[1] or (len(words) > 2 and words[2].startswith('=')):
            continue                            # a constant (NAME=value), not a field
        base = words[0].split('[', 1)[0].split('<=', 1)[0]
        if base in PRIMITIVES:
            continue
        if '/' in base:
            dep = _short(base)
        elif base == 'Header':
            dep = 'std_msgs/Header'             # the one implicit package (as in ROS 1)
        else:
            dep = '%s/%s' % (package, base)     # same package
        if dep not in out:
            out.append(dep)
    return out


def message_definition(type_name):
    """The full ros2msg definition of a type, as rosbag2 stores it in a schema."""
    top = _short(type_name)
    text = msg_text(top)
    parts = [text]
    seen = {top}
    pending = list(field_types(text, top.split('/')[0]))
    while pending:                              # depth first, each dependency once
        dep = pending.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = msg_text(dep)
        parts.append('%s\nMSG: %s\n%s' % (DELIMITER, dep, dep_text))
        pending[:0] = [d for d in field_types(dep_text, dep.split('/')[0]) if d not in seen]
    return ''.join(p if p.endswith('\n') else p + '\n' for p in parts)


# -- CDR (XCDR1, little endian) of the one message synthesized here -----------------------------
ENCAPSULATION = b'\x00\x01\x00\x00'


class _Cdr:
    """A little-endian CDR payload; alignment counts from the start of the payload."""

    def __init__(self):
        self.buf = bytearray()

    def align(self, n):
        self.buf.extend(b'\x00' * (-len(self.buf) % n))

    def pack(self, fmt, *values, align=1):
        self.align(align)
        self.buf.extend(struct.pack('<' + fmt, *values))

    def string(self, text):
        data = text.encode('utf-8')
        self.pack('I', len(data) + 1, align=4)
        self.buf.extend(data + b'\x00')

    def transform_stamped(self, sec, nanosec, frame_id, child_frame_id, translation, rotation):
        self.pack('iI', sec, nanosec, align=4)
        self.string(frame_id)
        self.string(child_frame_id)
        for value in tuple(translation) + tuple(rotation):
            self.pack('d', float(value), align=8)


def transform_stamped_cdr(sec, nanosec, frame_id, child_frame_id, translation, rotation):
    """A serialized geometry_msgs/msg/TransformStamped (what tf_message_cdr holds one of)."""
    cdr = _Cdr()
    cdr.transform_stamped(sec, nanosec, frame_id, child_frame_id, translation, rotation)
    return ENCAPSULATION + bytes(cdr.buf)


def tf_message_cdr(transforms):
    """A serialized tf2_msgs/msg/TFMessage; ``transforms``: (sec, nanosec, frame_id,
    child_frame_id, (x, y, z), (qx, qy, qz, qw)) each."""
    cdr = _Cdr()
    cdr.pack('I', len(transforms), align=4)
    for t in transforms:
        cdr.transform_stamped(*t)
    return ENCAPSULATION + bytes(cdr.buf)


def _read_string(data, pos):
    pos += -(pos - 4) % 4
    (n,) = struct.unpack_from('<I', data, pos)
    pos += 4
    return data[pos:pos + n - 1].decode('utf-8'), pos + n


def odometry_pose(data):
    """(sec, nanosec, frame_id, child_frame_id, (x, y, z), (qx, qy, qz, qw)) of a serialized
    nav_msgs/msg/Odometry, read at its CDR offsets (no deserialisation of the covariances and
    the twist). ValueError for bytes that are not little-endian CDR."""
    if len(data) < 16 or bytes(data[:2]) != b'\x00\x01':
        raise ValueError('not a little-endian CDR payload')
    try:
        sec, nanosec = struct.unpack_from('<iI', data, 4)
        frame_id, pos = _read_string(data, 12)
        child, pos = _read_string(data, pos)
        pos += -(pos - 4) % 8
        values = struct.unpack_from('<7d', data, pos)
    except (struct.error, UnicodeDecodeError) as exc:
        raise ValueError('truncated or malformed Odometry: %s' % exc) from None
    return sec, nanosec, frame_id, child, values[:3], values[3:]


def tf_from_odometry(data, child_frame_id='base_link'):
    """The /tf message (odom frame -> ``child_frame_id``) of one serialized Odometry."""
    sec, nanosec, frame_id, _, position, orientation = odometry_pose(data)
    return tf_message_cdr([(sec, nanosec, frame_id, child_frame_id, position, orientation)])


def topic_channel(channels, topic, type_name, create):
    """The channel of ``topic`` in ``channels`` (topic -> (channel, type name)), made by
    ``create()`` at its first use; a topic carries one type (ValueError for another)."""
    known = channels.get(topic)
    if known is not None:
        if known[1] != type_name:
            raise ValueError('%s carries %s, not %s' % (topic, known[1], type_name))
        return known[0]
    channel = create()
    channels[topic] = (channel, type_name)
    return channel


# -- the file ------------------------------------------------------------------------------------
class _FlushingStream:
    """What the mcap writer writes to: every write (a whole chunk, or the records around the
    chunks) reaches the operating system at once, so a killed process leaves them on disk."""

    def __init__(self, f):
        self.f = f

    def write(self, data):
        n = self.f.write(data)
        self.f.flush()
        return n

    def tell(self):
        return self.f.tell()


class BagWriter:
    """An MCAP file written message by message (see the module docstring)."""

    def __init__(self, path, chunk_size=CHUNK_SIZE, library='uhlm_ros'):
        from mcap.writer import CompressionType, Writer
        self.path = path
        self._file = open(path, 'wb')
        self._writer = Writer(_FlushingStream(self._file), chunk_size=chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library=library)
        self._schemas = {}      # type name -> schema id
        self._channels = {}     # topic -> (channel id, type name)
        self.counts = {}        # topic -> messages written
        self.closed = False

    def schema(self, type_name):
        """The schema id of a type (registered at its first use)."""
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode('utf-8'))
        return self._schemas[type_name]

    def channel(self, topic, type_name):
        """The channel id of a topic (registered at its first use; one type per topic)."""
        def register():
            channel_id = self._writer.register_channel(
                topic=topic, message_encoding='cdr', schema_id=self.schema(type_name))
            self.counts[topic] = 0
            return channel_id
        return topic_channel(self._channels, topic, type_name, register)

    def write(self, topic, type_name, data, log_time, publish_time=None):
        """One serialized message; times in nanoseconds (publish time defaults to log time)."""
        if self.closed:
            return
        channel_id = self.channel(topic, type_name)
        self._writer.add_message(channel_id=channel_id, log_time=int(log_time), data=bytes(data),
                                 publish_time=int(log_time if publish_time is None
                                                  else publish_time),
                                 sequence=self.counts[topic])
        self.counts[topic] += 1

    @property
    def messages(self):
        return sum(self.counts.values())

    def close(self):
        """Write the last chunk, the summary and the footer; close the file (idempotent)."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def info(self):
        """{path, bytes, messages} for summary.json."""
        return {'path': self.path, 'bytes': os.path.getsize(self.path),
                'messages': self.messages}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_unfinished(path):
    """(topic, log_time, data) of every message in the complete chunks of an MCAP file, also
    of one whose writer never closed (no summary, no footer): mcap's non-seeking reader goes
    through the records in file order and stops at the end of the last whole one."""
    from mcap.exceptions import EndOfFile
    from mcap.reader import NonSeekingReader
    out = []
    with open(path, 'rb') as f:
        reader = NonSeekingReader(f)
        try:
            for _, channel, message in reader.iter_messages(log_time_order=False):
                out.append((channel.topic, message.log_time, message.data))
        except EndOfFile:
            pass
    return out
