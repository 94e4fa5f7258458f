"""rosbag2-compatible MCAP bags without rosbag2: a folder with ``metadata.yaml`` and one ``.mcap``
file of CDR messages whose ``ros2msg`` schemas come from the installed ``.msg`` files, so that
``ros2 bag info``, ``ros2 bag play`` and Foxglove read it unchanged. Core code: no rclpy."""

from __future__ import annotations

import pathlib
import re
from struct import error as struct_error
from dataclasses import dataclass, field

import yaml
from mcap.writer import CompressionType, Writer

_BUILTINS = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
             'int64', 'uint64', 'string', 'wstring'}
_SEPARATOR = '=' * 80


class BagError(RuntimeError):
    """A bag that cannot be read or written; the message names the file and what is wrong."""


def msg_file(type_name: str) -> pathlib.Path:
    """The installed .msg file of 'pkg/msg/Type' (found through the ament index)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    pkg, _, name = type_name.split('/')
    try:
        path = pathlib.Path(get_package_share_directory(pkg)) / 'msg' / f'{name}.msg'
    except PackageNotFoundError:
        raise BagError(f'message package {pkg} is not on AMENT_PREFIX_PATH') from None
    if not path.is_file():
        raise BagError(f'no definition of {type_name} at {path}')
    return path


def _field_types(text: str, pkg: str) -> list[str]:
    """The non-builtin field types a .msg text refers to, as 'pkg/msg/Type'."""
    found = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) < 2 or '=' in parts[1] or (len(parts) > 2 and parts[2].startswith('=')):
            continue  # a constant
        base = re.sub(r'\[.*\]$', '', parts[0])
        base = re.sub(r'<=\d+$', '', base)
        if base in _BUILTINS:
            continue
        if base == 'Header':
            found.append('std_msgs/msg/Header')
        elif '/' in base:
            dep_pkg, dep_name = base.split('/')[0], base.split('/')[-1]
            found.append(f'{dep_pkg}/msg/{dep_name}')
        else:
            found.append(f'{pkg}/msg/{base}')
    return found


def message_definition(type_name: str) -> str:
    """The full ros2msg definition: the type's text, then each dependency once, rosbag2-style."""
    main = msg_file(type_name).read_text()
    seen: list[str] = []
    queue = _field_types(main, type_name.split('/')[0])
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.append(dep)
        queue.extend(_field_types(msg_file(dep).read_text(), dep.split('/')[0]))
    parts = [main.rstrip('\n')]
    for dep in seen:
        pkg, _, name = dep.split('/')
        parts.append(f'{_SEPARATOR}\nMSG: {pkg}/{name}\n' + msg_file(dep).read_text().rstrip('\n'))
    return '\n'.join(parts) + '\n'


class _FlushingFile:
    """A buffered file that flushes after every write: the MCAP writer writes whole chunks (and
    the records between them) at once, so each completed chunk is on disk when the call returns."""

    def __init__(self, raw) -> None:
        self._raw = raw

    def write(self, data) -> int:
        written = self._raw.write(data)
        self._raw.flush()
        return written

    def tell(self) -> int:
        return self._raw.tell()

    def close(self) -> None:
        self._raw.close()


@dataclass
class BagWriter:
    """Writes one bag folder. Chunks are small and the file unbuffered, so a writer killed mid-run
    leaves an MCAP file readable up to its last complete chunk."""

    folder: pathlib.Path
    chunk_size: int = 64 * 1024
    counts: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    first_ns: int | None = None
    last_ns: int = 0

    def __post_init__(self) -> None:
        self.folder = pathlib.Path(self.folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise BagError(f'bag folder {self.folder} exists and is not empty')
        self.folder.mkdir(parents=True, exist_ok=True)
        self.file_name = f'{self.folder.name}_0.mcap'
        self._stream = _FlushingFile(open(self.folder / self.file_name, 'wb'))
        self._writer = Writer(self._stream, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='isac-uav')
        self._channels: dict[str, int] = {}

    def add_topic(self, topic: str, type_name: str) -> None:
        schema_id = self._writer.register_schema(name=type_name, encoding='ros2msg',
                                                 data=message_definition(type_name).encode())
        self._channels[topic] = self._writer.register_channel(topic=topic, message_encoding='cdr',
                                                              schema_id=schema_id)
        self.types[topic] = type_name
        self.counts[topic] = 0

    def write(self, topic: str, cdr: bytes, log_time_ns: int) -> None:
        self._writer.add_message(self._channels[topic], log_time=log_time_ns, data=cdr, publish_time=log_time_ns,
                                 sequence=self.counts[topic])
        self.counts[topic] += 1
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns, log_time_ns)
        self.last_ns = max(self.last_ns, log_time_ns)

    def close(self) -> None:
        self._writer.finish()
        self._stream.close()
        (self.folder / 'metadata.yaml').write_text(yaml.safe_dump(self.metadata(), sort_keys=False))

    def metadata(self) -> dict:
        start = self.first_ns or 0
        duration = max(self.last_ns - start, 0)
        total = sum(self.counts.values())
        return {'rosbag2_bagfile_information': {
            'version': 5, 'storage_identifier': 'mcap', 'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start}, 'message_count': total,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t, 'type': self.types[t], 'serialization_format': 'cdr',
                                    'offered_qos_profiles': ''}, 'message_count': self.counts[t]}
                for t in self.types],
            'compression_format': '', 'compression_mode': '', 'relative_file_paths': [self.file_name],
            'files': [{'path': self.file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': total}]}}


def mcap_file_of(bag: pathlib.Path) -> pathlib.Path:
    bag = pathlib.Path(bag)
    if bag.is_file():
        return bag
    if not bag.exists():
        raise BagError(f'{bag} does not exist')
    files = sorted(bag.glob('*.mcap'))
    if not files:
        raise BagError(f'{bag} holds no .mcap file')
    return files[0]


def read_messages(bag: pathlib.Path, topics: list[str] | None = None, *, allow_truncated: bool = False):
    """Yields (topic, type_name, log_time_ns, decoded message, raw cdr) from a bag folder or .mcap file.

    Raises :class:`BagError` for a missing or non-MCAP file, and for a truncated one (a recorder
    that was killed) unless ``allow_truncated``: then it reads up to the last complete chunk.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, SeekingReader
    from mcap_ros2.decoder import DecoderFactory
    path = mcap_file_of(bag)
    with open(path, 'rb') as stream:
        head = stream.read(8)
        if head != b'\x89MCAP0\r\n':
            raise BagError(f'{path} is not an MCAP file (it starts with {head!r})')
        stream.seek(0)
        factories = [DecoderFactory()]
        try:
            reader = SeekingReader(stream, decoder_factories=factories)
            reader.get_summary()
        except (McapError, EOFError, ValueError, struct_error) as exc:
            if not allow_truncated:
                raise BagError(f'{path} is truncated or damaged ({type(exc).__name__}): the recorder was '
                               'probably stopped without closing it; read it with allow_truncated (replay '
                               '--allow-truncated) to get the messages up to its last complete chunk') from None
            stream.seek(0)
            reader = NonSeekingReader(stream, decoder_factories=factories)
        wanted = set(topics) if topics else None
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                if wanted is None or channel.topic in wanted:
                    yield channel.topic, schema.name, message.log_time, decoded, message.data
        except (McapError, EOFError, ValueError, struct_error) as exc:
            if not allow_truncated:
                raise BagError(f'{path} is damaged: {type(exc).__name__}: {exc}') from None
