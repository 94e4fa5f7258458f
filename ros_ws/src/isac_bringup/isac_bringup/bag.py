"""rosbag2-compatible MCAP bags without rosbag2: a folder with ``metadata.yaml`` and one or more
``.mcap`` storage files (``bag_0.mcap``, ``bag_1.mcap``, ... as rosbag2 splits them) of CDR
messages whose ``ros2msg`` schemas come from the installed ``.msg`` files, so that ``ros2 bag
info``, ``ros2 bag play`` and Foxglove read it unchanged. A recorder that is restarted after a crash
appends the next storage file to the same bag, so the recording has a gap, not an end. Core code:
no rclpy."""

from __future__ import annotations

import collections
import hashlib
import pathlib
import re
from struct import error as struct_error
from dataclasses import dataclass, field

import yaml
from mcap.exceptions import McapError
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
    """Writes one storage file of a bag folder. Chunks are small and the file unbuffered, so a
    writer killed mid-run leaves an MCAP file readable up to its last complete chunk.

    ``append=True`` adds the next storage file to a bag that already has some (a restarted
    recorder). A recorder that starts late is handed the transient-local history of every topic:
    what the earlier files already hold is not written again.
    """

    folder: pathlib.Path
    append: bool = False
    chunk_size: int = 64 * 1024
    counts: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    repeats_skipped: int = 0

    def __post_init__(self) -> None:
        self.folder = pathlib.Path(self.folder)
        earlier = storage_files(self.folder) if self.folder.is_dir() else []
        if self.folder.exists() and any(self.folder.iterdir()) and not (self.append and earlier):
            raise BagError(f'bag folder {self.folder} exists and is not empty'
                           + (' and holds no storage file to append to' if self.append else ''))
        self.folder.mkdir(parents=True, exist_ok=True)
        self._known = _recent_digests(earlier) if self.append else {}
        index = 1 + max((_file_index(f) for f in earlier), default=-1)
        self.file_name = f'{self.folder.name}_{index}.mcap'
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
        known = self._known.get(topic)
        if known and _digest(cdr) in known:
            self.repeats_skipped += 1
            return
        self._writer.add_message(self._channels[topic], log_time=log_time_ns, data=cdr, publish_time=log_time_ns,
                                 sequence=self.counts[topic])
        self.counts[topic] += 1

    def close(self) -> None:
        self._writer.finish()
        self._stream.close()
        (self.folder / 'metadata.yaml').write_text(yaml.safe_dump(bag_metadata(self.folder), sort_keys=False))


def _digest(cdr: bytes) -> bytes:
    return hashlib.blake2b(cdr, digest_size=16).digest()


# A late recorder is handed at most the topic's history depth again (SLOT_QOS keeps 200).
_HISTORY_KEPT = 1000


def _recent_digests(files: list[pathlib.Path]) -> dict[str, set[bytes]]:
    recent: dict[str, collections.deque] = {}
    for path in files:
        for topic, _, _, raw in _iter_raw(path, allow_truncated=True):
            recent.setdefault(topic, collections.deque(maxlen=_HISTORY_KEPT)).append(_digest(raw))
    return {topic: set(digests) for topic, digests in recent.items()}


def _file_index(path: pathlib.Path) -> int:
    match = re.search(r'_(\d+)\.mcap$', path.name)
    return int(match.group(1)) if match else 0


def storage_files(folder: pathlib.Path) -> list[pathlib.Path]:
    """The bag's .mcap files in recording order: as metadata.yaml lists them, else by index."""
    folder = pathlib.Path(folder)
    meta = folder / 'metadata.yaml'
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
            listed = [folder / name for name in info['relative_file_paths']]
        except (yaml.YAMLError, KeyError, TypeError):
            listed = []
        if listed and all(f.is_file() for f in listed):
            return listed
    return sorted(folder.glob('*.mcap'), key=lambda f: (_file_index(f), f.name))


@dataclass
class FileStats:
    counts: dict[str, int]
    types: dict[str, str]
    start_ns: int
    end_ns: int
    complete: bool  # closed by its writer; False: cut short (its recorder was killed)


def file_stats(path: pathlib.Path) -> FileStats:
    """Message counts per topic and the time span of one storage file: from its summary when the
    writer closed it, else by reading it up to its last complete chunk."""
    from mcap.reader import SeekingReader
    with open(path, 'rb') as stream:
        try:
            summary = SeekingReader(stream).get_summary()
        except _READ_ERRORS:
            summary = None
        if summary is not None and summary.statistics is not None:
            stats = summary.statistics
            topics = {cid: ch.topic for cid, ch in summary.channels.items()}
            types = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
            counts = {topics[cid]: n for cid, n in stats.channel_message_counts.items()}
            return FileStats({t: counts.get(t, 0) for t in types}, types, stats.message_start_time,
                             stats.message_end_time, True)
    counts, types, times = {}, {}, []
    for topic, type_name, log_ns, _ in _iter_raw(path, allow_truncated=True):
        counts[topic] = counts.get(topic, 0) + 1
        types[topic] = type_name
        times.append(log_ns)
    return FileStats(counts, types, min(times, default=0), max(times, default=0), False)


def bag_metadata(folder: pathlib.Path) -> dict:
    """metadata.yaml (rosbag2 version 5) for every storage file in the folder."""
    files = storage_files(folder)
    stats = [file_stats(f) for f in files]
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    for st in stats:
        types.update(st.types)
        for topic, n in st.counts.items():
            counts[topic] = counts.get(topic, 0) + n
    nonempty = [st for st in stats if sum(st.counts.values())]
    start = min((st.start_ns for st in nonempty), default=0)
    end = max((st.end_ns for st in nonempty), default=start)

    def span(st):
        return {'starting_time': {'nanoseconds_since_epoch': st.start_ns},
                'duration': {'nanoseconds': max(st.end_ns - st.start_ns, 0)}}

    return {'rosbag2_bagfile_information': {
        'version': 5, 'storage_identifier': 'mcap', 'duration': {'nanoseconds': max(end - start, 0)},
        'starting_time': {'nanoseconds_since_epoch': start}, 'message_count': sum(counts.values()),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t, 'type': types[t], 'serialization_format': 'cdr',
                                'offered_qos_profiles': ''}, 'message_count': counts.get(t, 0)}
            for t in types],
        'compression_format': '', 'compression_mode': '', 'relative_file_paths': [f.name for f in files],
        'files': [{'path': f.name, **span(st), 'message_count': sum(st.counts.values())}
                  for f, st in zip(files, stats)]}}


def _listed_counts(folder: pathlib.Path) -> dict[str, int] | None:
    """Per storage file, the message count metadata.yaml gives (None without a readable one)."""
    try:
        info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        return {entry['path']: int(entry['message_count']) for entry in info['files']}
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return None


# What the mcap readers raise on a file cut short or damaged.
_READ_ERRORS = (McapError, EOFError, ValueError, struct_error)


def _iter_raw(path: pathlib.Path, *, allow_truncated: bool, decoded: bool = False):
    """(topic, type name, log time, cdr[, decoded]) of one storage file, in file order. A file cut
    short raises :class:`BagError` unless ``allow_truncated``: then it ends at its last complete chunk."""
    from mcap.reader import NonSeekingReader, SeekingReader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as stream:
        head = stream.read(8)
        if head != b'\x89MCAP0\r\n':
            raise BagError(f'{path} is not an MCAP file (it starts with {head!r})')
        stream.seek(0)
        factories = [DecoderFactory()] if decoded else []
        try:
            reader = SeekingReader(stream, decoder_factories=factories)
            reader.get_summary()
        except _READ_ERRORS as exc:
            if not allow_truncated:
                raise BagError(f'{path} is truncated or damaged ({type(exc).__name__}): the recorder was '
                               'probably stopped without closing it; read it with allow_truncated (replay '
                               '--allow-truncated) to get the messages up to its last complete chunk') from None
            stream.seek(0)
            reader = NonSeekingReader(stream, decoder_factories=factories)
        try:
            if decoded:
                for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
                    yield channel.topic, schema.name, message.log_time, message.data, msg
            else:
                for schema, channel, message in reader.iter_messages(log_time_order=False):
                    yield channel.topic, schema.name if schema else '', message.log_time, message.data
        except _READ_ERRORS as exc:
            if not allow_truncated:
                raise BagError(f'{path} is damaged: {type(exc).__name__}: {exc}') from None


def read_messages(bag: pathlib.Path, topics: list[str] | None = None, *, allow_truncated: bool = False):
    """Yields (topic, type_name, log_time_ns, decoded message, raw cdr) from a bag folder (every
    storage file, in order) or one .mcap file.

    Raises :class:`BagError` for a missing or non-MCAP file, and for a truncated one (a recorder
    that was killed) unless ``allow_truncated``: then it reads up to the last complete chunk. A
    storage file that metadata.yaml lists is read as far as it goes (a recorder that was restarted
    left it short, and the metadata counted it so); fewer messages than listed is an error.
    """
    bag = pathlib.Path(bag)
    if not bag.exists():
        raise BagError(f'{bag} does not exist')
    files = [bag] if bag.is_file() else storage_files(bag)
    if not files:
        raise BagError(f'{bag} holds no .mcap file')
    listed = _listed_counts(bag) if bag.is_dir() else None
    wanted = set(topics) if topics else None
    for path in files:
        expected = listed.get(path.name) if listed else None
        read = 0
        for topic, type_name, log_ns, raw, msg in _iter_raw(path, allow_truncated=allow_truncated or expected is not None,
                                                            decoded=True):
            read += 1
            if wanted is None or topic in wanted:
                yield topic, type_name, log_ns, msg, raw
        if expected is not None and read < expected and not allow_truncated:
            raise BagError(f'{path} holds {read} messages where metadata.yaml lists {expected}: it is damaged')
