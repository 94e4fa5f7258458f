"""rosbag2-compatible MCAP bags without rosbag2: a folder with ``metadata.yaml`` and one or more
``.mcap`` storage files (``bag_0.mcap``, ``bag_1.mcap``, ... as rosbag2 splits them) of CDR
messages whose ``ros2msg`` schemas come from the installed ``.msg`` files, so that ``ros2 bag
info``, ``ros2 bag play`` and Foxglove read it unchanged. A recorder that is restarted after a crash
appends the next storage file to the same bag, so the recording has a gap, not an end. Core code:
no rclpy."""

from __future__ import annotations

import collections
import hashlib
import json
import os
import pathlib
import re
from dataclasses import dataclass, field

import yaml
from mcap.writer import CompressionType, Writer

from isac_common import topics
from isac_common.cdr import clock_stamp

_BUILTINS = {
    'bool',
    'byte',
    'char',
    'float32',
    'float64',
    'int8',
    'uint8',
    'int16',
    'uint16',
    'int32',
    'uint32',
    'int64',
    'uint64',
    'string',
    'wstring',
}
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


def type_description_hash(type_name: str) -> str:
    """The RIHS01 hash of a message type, as rosidl generated it beside the .msg (Type.json);
    '' when that file is missing or unreadable (a bag still records, as rosbag2 does for types
    without one)."""
    import json

    try:
        info = json.loads(msg_file(type_name).with_suffix('.json').read_text())
        return next(h['hash_string'] for h in info['type_hashes'] if h['type_name'] == type_name)
    except (BagError, OSError, ValueError, KeyError, TypeError, StopIteration):
        return ''


# rmw's "unspecified" duration, as rosbag2 writes deadline, lifespan and lease when none is set.
_UNSPECIFIED = {'sec': 0, 'nsec': 0}


def offered_qos_profiles(topic_name: str) -> list[dict]:
    """What the contract's publishers offer on a (resolved) topic, in rosbag2's version 9 form;
    [] for a topic outside the contract."""
    found = topics.split(topic_name)
    if found is None:
        return []
    policies = topics.QOS_POLICIES[found[1].qos]
    return [
        {
            **policies,
            'deadline': dict(_UNSPECIFIED),
            'lifespan': dict(_UNSPECIFIED),
            'liveliness': 'system_default',
            'liveliness_lease_duration': dict(_UNSPECIFIED),
            'avoid_ros_namespace_conventions': False,
        }
    ]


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
    """An unbuffered file: the MCAP writer writes whole chunks (and the records between them) at
    once, so each completed chunk is on disk when the call returns. A write that fails (a full
    disk) is cut back to the end of the last whole write, so that the file holds whole records
    only, and the error is raised."""

    def __init__(self, path: pathlib.Path) -> None:
        self._raw = open(path, 'wb', buffering=0)
        self.good_end = 0

    def write(self, data) -> int:
        view = memoryview(data)
        try:
            while view:
                view = view[self._raw.write(view) :]
        except OSError:
            os.ftruncate(self._raw.fileno(), self.good_end)
            self._raw.seek(self.good_end)
            raise
        self.good_end = self._raw.tell()
        return len(data)

    def cut_to(self, end: int) -> None:
        """Drop everything after ``end`` (a record boundary): a chunk whose message index or summary
        could not follow it is dropped whole, so that what is left reads as it was counted."""
        os.ftruncate(self._raw.fileno(), end)
        self._raw.seek(end)
        self.good_end = end

    def tell(self) -> int:
        return self._raw.tell()

    def close(self) -> None:
        self._raw.close()


# metadata.yaml's custom_data key (rosbag2's field for a writer's own strings) under which the
# recorder names what it received but could not keep: JSON, per topic.
LOST_KEY = 'isac_uav.lost_messages'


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
    # Why writing stopped (a full disk, say): from then on each message is counted lost, not kept.
    write_error: str | None = None
    # Per topic: messages not in the bag, the span of their header stamps, and why (count_lost).
    lost: dict[str, dict] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.folder = pathlib.Path(self.folder)
        earlier = storage_files(self.folder) if self.folder.is_dir() else []
        if self.folder.exists() and any(self.folder.iterdir()) and not (self.append and earlier):
            raise BagError(
                f'bag folder {self.folder} exists and is not empty'
                + (' and holds no storage file to append to' if self.append else '')
            )
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagError(f'cannot create the bag folder {self.folder}: {exc.strerror or exc}') from None
        self._known = _recent_digests(earlier) if self.append else {}
        index = 1 + max((_file_index(f) for f in mcap_files(self.folder)), default=-1)
        self.file_name = f'{self.folder.name}_{index}.mcap'
        path = self.folder / self.file_name
        stream = None
        try:
            self._stream = stream = _FlushingFile(path)
            self._writer = Writer(self._stream, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
            self._writer.start(profile='ros2', library='isac-uav')
        except OSError as exc:  # a full or read-only disk: no empty storage file left behind
            if stream is not None:
                stream.close()
            path.unlink(missing_ok=True)
            raise BagError(f'cannot write {path}: {exc.strerror or exc}') from None
        self._channels: dict[str, int] = {}
        self._unflushed: list[tuple[str, bytes]] = []  # (topic, message) of the chunk being built

    @property
    def earlier_topics(self) -> set[str]:
        """The topics of which the bag's earlier files hold a message (appending only)."""
        return set(self._known)

    def add_topic(self, topic: str, type_name: str) -> None:
        schema_id = self._writer.register_schema(
            name=type_name, encoding='ros2msg', data=message_definition(type_name).encode()
        )
        # As rosbag2's MCAP storage writes a channel (the ros2 profile): its QoS as a YAML string, and
        # the type's hash. A reader of bag folders (rosbags) matches each channel to metadata.yaml's
        # topic by them; without them it reads none of the channel's messages.
        metadata = {
            'offered_qos_profiles': yaml.safe_dump(offered_qos_profiles(topic), sort_keys=False),
            'topic_type_hash': type_description_hash(type_name),
        }
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=schema_id, metadata=metadata
        )
        self.types[topic] = type_name
        self.counts[topic] = 0

    def write(self, topic: str, cdr: bytes, log_time_ns: int) -> None:
        known = self._known.get(topic)
        if known and _digest(cdr) in known:
            self.repeats_skipped += 1
            return
        if self.write_error is not None:
            self.count_lost(topic, 1, _stamp_ns(cdr), 'not written: ' + self.write_error)
            return
        self._unflushed.append((topic, cdr))
        end = self._stream.good_end
        self.counts[topic] += 1
        try:
            self._writer.add_message(
                self._channels[topic],
                log_time=log_time_ns,
                data=cdr,
                publish_time=log_time_ns,
                sequence=self.counts[topic] - 1,
            )
        except OSError as exc:
            self._stream.cut_to(end)  # the chunk of the unflushed messages may be on disk without its index
            self._stop_writing(exc)
            return
        if self._stream.good_end != end:  # a chunk went to disk, with every message added so far
            self._unflushed.clear()

    def _stop_writing(self, exc: OSError) -> None:
        """The disk refused a write: the chunk being built is lost with its messages (the file is
        cut back to its last whole record), and so is every message after it."""
        self.write_error = f'{self.file_name}: {exc.strerror or exc}'
        for topic, cdr in self._unflushed:
            self.count_lost(topic, 1, _stamp_ns(cdr), 'not written: ' + self.write_error)
            self.counts[topic] -= 1
        self._unflushed.clear()

    def count_lost(self, topic: str, count: int, stamp_ns: int | None, cause: str) -> None:
        """``count`` messages of ``topic`` not in the bag, stamped ``stamp_ns`` (their header's:
        every topic of the contract starts with one; None where it does not read)."""
        entry = self.lost.setdefault(
            topic, {'messages': 0, 'first_stamp_ns': stamp_ns, 'last_stamp_ns': stamp_ns, 'causes': {}}
        )
        entry['messages'] += count
        if stamp_ns is not None:
            entry['first_stamp_ns'] = min(
                entry['first_stamp_ns'] if entry['first_stamp_ns'] is not None else stamp_ns, stamp_ns
            )
            entry['last_stamp_ns'] = max(entry['last_stamp_ns'] or 0, stamp_ns)
        entry['causes'][cause] = entry['causes'].get(cause, 0) + count

    def close(self) -> None:
        """Finishes the file and writes metadata.yaml, with what was lost in its custom_data. A
        disk that is still full makes the last chunk lost too; BagError if metadata.yaml cannot
        be written (the bag is then readable as one whose recorder was killed)."""
        if self.write_error is None:
            end = self._stream.good_end
            try:
                self._writer.finish()
            except OSError as exc:
                self._stream.cut_to(end)
                self._stop_writing(exc)
        self._stream.close()
        try:
            earlier = recorded_losses(self.folder)  # a recorder before this one (append) counted these
        except BagError:
            earlier = {}
        for topic, entry in earlier.items():
            for cause, count in entry['causes'].items():
                self.count_lost(topic, count, entry['first_stamp_ns'], cause)
                self.count_lost(topic, 0, entry['last_stamp_ns'], cause)
        metadata = bag_metadata(self.folder)
        if self.lost:
            metadata['rosbag2_bagfile_information']['custom_data'][LOST_KEY] = json.dumps(self.lost, sort_keys=True)
        try:
            (self.folder / 'metadata.yaml').write_text(yaml.safe_dump(metadata, sort_keys=False))
        except OSError as exc:
            (self.folder / 'metadata.yaml').unlink(missing_ok=True)
            raise BagError(f'cannot write {self.folder / "metadata.yaml"}: {exc.strerror or exc}') from None


def _stamp_ns(cdr: bytes) -> int | None:
    stamp = clock_stamp(cdr)  # the leading Time of a Clock, or of any message's Header
    return None if stamp is None or stamp[0] < 0 else stamp[0] * 1_000_000_000 + stamp[1]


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


MAX_METADATA_BYTES = 1 << 20
SUPPORTED_VERSIONS = range(1, 10)  # rosbag2 metadata versions read here
METADATA_VERSION = 9  # what Jazzy's rosbag2 writes, and so do we


def _inside(folder: pathlib.Path, path: pathlib.Path) -> bool:
    """``path`` is a regular file that lies in ``folder`` itself, also once every link is followed."""
    try:
        return path.resolve(strict=True).parent == folder.resolve(strict=True) and path.resolve().is_file()
    except (OSError, RuntimeError):
        return False


def recorded_losses(folder: pathlib.Path) -> dict[str, dict]:
    """What the recorder named as lost (metadata.yaml's custom_data, LOST_KEY), checked field by
    field as any file from outside: BagError for one that is not what the recorder writes."""
    custom = (read_metadata(folder) or {}).get('custom_data')
    text = custom.get(LOST_KEY) if isinstance(custom, dict) else None
    if text is None:
        return {}
    try:
        lost = json.loads(text) if isinstance(text, str) else None
    except (ValueError, RecursionError):
        lost = None

    def count(value) -> bool:
        return isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 2**63

    def valid(entry) -> bool:
        stamps = (entry.get('first_stamp_ns'), entry.get('last_stamp_ns')) if isinstance(entry, dict) else (-1, -1)
        return (
            isinstance(entry, dict)
            and count(entry.get('messages'))
            and isinstance(entry.get('causes'), dict)
            and (stamps == (None, None) or (count(stamps[0]) and count(stamps[1])))
            and all(isinstance(c, str) and count(n) for c, n in entry['causes'].items())
        )

    if not isinstance(lost, dict) or not all(isinstance(t, str) and valid(e) for t, e in lost.items()):
        raise BagError(
            f'{pathlib.Path(folder) / "metadata.yaml"}: custom_data {LOST_KEY} is not what a recorder writes'
        )
    return lost


def read_metadata(folder: pathlib.Path) -> dict | None:
    """The checked ``rosbag2_bagfile_information`` of a bag folder, None without a metadata.yaml.

    Raises :class:`BagError` for one that cannot be trusted: too large, not YAML, a version not
    read here, or storage files that are absolute, climb out with '..', are links leaving the folder,
    or are listed more than once.
    """
    folder = pathlib.Path(folder)
    meta = folder / 'metadata.yaml'
    if not meta.exists():
        return None
    where = f'{meta}'
    if not _inside(folder, meta) or meta.stat().st_size > MAX_METADATA_BYTES:
        raise BagError(f'{where} is not a regular file of at most {MAX_METADATA_BYTES} bytes inside the bag folder')
    try:
        info = yaml.safe_load(meta.read_text(errors='replace'))
    except (yaml.YAMLError, RecursionError):
        raise BagError(f'{where} is not valid YAML') from None
    info = info.get('rosbag2_bagfile_information') if isinstance(info, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{where} has no 'rosbag2_bagfile_information' mapping")
    version = info.get('version')
    if not isinstance(version, int) or isinstance(version, bool) or version not in SUPPORTED_VERSIONS:
        raise BagError(
            f'{where}: version {repr(version)[:20]} is not one of {SUPPORTED_VERSIONS.start}..'
            f'{SUPPORTED_VERSIONS.stop - 1}'
        )
    names = info.get('relative_file_paths')
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise BagError(f'{where}: relative_file_paths must be a list of file names')
    seen: set = set()
    for name in names:
        rel = pathlib.PurePosixPath(name)
        if rel.is_absolute() or '..' in rel.parts or len(rel.parts) != 1:
            raise BagError(f'{where}: storage file {name[:80]!r} is not a plain file name inside the bag folder')
        if not _inside(folder, folder / name):
            raise BagError(f'{where}: storage file {name[:80]!r} is missing, or a link that leaves the bag folder')
        # Listed twice (under one spelling or another, or as a second link to the same file), a
        # file would be read again and again: 86 424 listings of one file made replay never play.
        stat = (folder / name).stat()
        if (stat.st_dev, stat.st_ino) in seen:
            raise BagError(f'{where}: storage file {name[:80]!r} is listed more than once')
        seen.add((stat.st_dev, stat.st_ino))
    return info


def storage_files(folder: pathlib.Path) -> list[pathlib.Path]:
    """The bag's .mcap files in recording order: as metadata.yaml lists them (checked), else by
    index. A file that is a link leaving the folder is refused."""
    folder = pathlib.Path(folder)
    info = read_metadata(folder)
    if info is not None:
        return [folder / name for name in info['relative_file_paths']]
    return mcap_files(folder)


def ensure_metadata(folder: pathlib.Path) -> bool:
    """Writes the metadata.yaml of a bag whose recorder was killed before it closed it, from its
    storage files; True if it had to. BagError for a folder with no storage file."""
    folder = pathlib.Path(folder)
    if not (folder.is_dir() and storage_files(folder)):
        raise BagError(f'{folder} holds no storage file: no bag was written')
    if (folder / 'metadata.yaml').is_file():
        return False
    (folder / 'metadata.yaml').write_text(yaml.safe_dump(bag_metadata(folder), sort_keys=False))
    return True


def mcap_files(folder: pathlib.Path) -> list[pathlib.Path]:
    """Every .mcap file in the folder, by index; a link that leaves the folder is refused."""
    files = sorted(pathlib.Path(folder).glob('*.mcap'), key=lambda f: (_file_index(f), f.name))
    for path in files:
        if not _inside(pathlib.Path(folder), path):
            raise BagError(f'{path} is a link that leaves the bag folder: not read')
    return files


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
        except Exception:  # a summary section cut short or damaged: count by reading instead
            summary = None
        if summary is not None and summary.statistics is not None:
            stats = summary.statistics
            topics = {cid: ch.topic for cid, ch in summary.channels.items()}
            types = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
            counts = {topics[cid]: n for cid, n in stats.channel_message_counts.items()}
            return FileStats(
                {t: counts.get(t, 0) for t in types}, types, stats.message_start_time, stats.message_end_time, True
            )
    counts, types, times = {}, {}, []
    for topic, type_name, log_ns, _ in _iter_raw(path, allow_truncated=True):
        counts[topic] = counts.get(topic, 0) + 1
        types[topic] = type_name
        times.append(log_ns)
    return FileStats(counts, types, min(times, default=0), max(times, default=0), False)


def bag_metadata(folder: pathlib.Path) -> dict:
    """metadata.yaml as Jazzy's rosbag2 writes it (version 9: offered QoS as a list, the type
    hash, the distro) for every storage file in the folder (an older metadata.yaml may list fewer:
    a bag that was appended to since)."""
    files = mcap_files(folder)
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
        return {
            'starting_time': {'nanoseconds_since_epoch': st.start_ns},
            'duration': {'nanoseconds': max(st.end_ns - st.start_ns, 0)},
        }

    return {
        'rosbag2_bagfile_information': {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': max(end - start, 0)},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': sum(counts.values()),
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': t,
                        'type': types[t],
                        'serialization_format': 'cdr',
                        'offered_qos_profiles': offered_qos_profiles(t),
                        'type_description_hash': type_description_hash(types[t]),
                    },
                    'message_count': counts.get(t, 0),
                }
                for t in types
            ],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.name for f in files],
            'files': [
                {'path': f.name, **span(st), 'message_count': sum(st.counts.values())} for f, st in zip(files, stats)
            ],
            'custom_data': {},
            'ros_distro': 'jazzy',
        }
    }


def _listed_counts(folder: pathlib.Path) -> dict[str, int] | None:
    """Per storage file, the message count metadata.yaml gives (None without one)."""
    info = read_metadata(folder)
    if info is None:
        return None
    counts = {}
    for entry in info.get('files') or []:
        if (
            isinstance(entry, dict)
            and isinstance(entry.get('path'), str)
            and isinstance(entry.get('message_count'), int)
        ):
            counts[entry['path']] = entry['message_count']
    return counts


MAX_RECORD_BYTES = 256 << 20  # no record of a bag of this graph comes near; a damaged length must not allocate
# What one chunk may hold once decompressed: the recorder writes 64 KiB chunks, rosbag2's MCAP
# storage a few MiB. A chunk that announces or decompresses to more is refused before the memory
# is taken (a 131 KB chunk with a correct CRC decompressed to 4 GiB).
MAX_CHUNK_BYTES = 64 << 20


def _bounded_chunk(chunk):
    """The chunk with its records decompressed, at most MAX_CHUNK_BYTES of them whatever its header
    or its compressed frames claim; ValueError beyond."""
    from mcap.records import Chunk

    if chunk.uncompressed_size > MAX_CHUNK_BYTES:
        raise ValueError(f'it announces {chunk.uncompressed_size} bytes, more than {MAX_CHUNK_BYTES}')
    if chunk.compression == 'zstd':
        import zstandard

        reader = zstandard.ZstdDecompressor().stream_reader(chunk.data)
        data = reader.read(MAX_CHUNK_BYTES + 1)
    elif chunk.compression == 'lz4':
        import lz4.frame

        data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=MAX_CHUNK_BYTES + 1)
    elif chunk.compression == '':
        data = chunk.data
    else:
        raise ValueError(f'unknown compression {chunk.compression[:20]!r}')
    if len(data) > MAX_CHUNK_BYTES or len(data) != chunk.uncompressed_size:
        raise ValueError(
            f'it decompresses to {"more than " if len(data) > MAX_CHUNK_BYTES else ""}{len(data)} '
            f'bytes where it announces {chunk.uncompressed_size}'
        )
    return Chunk(
        compression='',
        data=data,
        message_end_time=chunk.message_end_time,
        message_start_time=chunk.message_start_time,
        uncompressed_crc=chunk.uncompressed_crc,
        uncompressed_size=chunk.uncompressed_size,
    )


@dataclass
class FileRead:
    """What reading one storage file met: messages read and skipped, damage with its offsets, and
    whether the file was whole (its footer reached) and what its own summary announced."""

    path: pathlib.Path
    messages: int = 0
    skipped_messages: int = 0
    damage: list[str] = field(default_factory=list)
    complete: bool = False
    announced: int | None = None

    def problems(self) -> list[str]:
        out = list(self.damage)
        if not self.complete and not self.damage:
            out.append('it ends before its footer (cut short: the recorder was probably killed)')
        if self.skipped_messages:
            out.append(f'{self.skipped_messages} message(s) that do not decode were skipped')
        if self.announced is not None and self.messages < self.announced:
            out.append(f'{self.messages} messages read where its summary announces {self.announced}')
        return out


class _Position:
    """A read-only file that tells how far it has been read (the offset of the next record)."""

    def __init__(self, raw) -> None:
        self._raw = raw
        self.offset = 0

    def read(self, n: int = -1) -> bytes:
        data = self._raw.read(n)
        self.offset += len(data)
        return data

    def readable(self) -> bool:
        return True


def _scan(path: pathlib.Path, report: FileRead, decoded):
    """(topic, type name, log time, cdr, decoded or None) of one storage file, record by record:
    a damaged chunk is reported with its offset and skipped; damaged framing ends the file there."""
    from mcap.records import Channel, Chunk, Footer, Message, Schema, Statistics
    from mcap.stream_reader import StreamReader, breakup_chunk
    from mcap_ros2.decoder import DecoderFactory

    schemas, channels, decoders = {}, {}, {}
    factory = DecoderFactory()
    with open(path, 'rb') as raw:
        if raw.read(8) != b'\x89MCAP0\r\n':
            raise BagError(f'{path} is not an MCAP file (no MCAP magic at its start)')
        raw.seek(0)
        stream = _Position(raw)
        records = StreamReader(stream, emit_chunks=True, record_size_limit=MAX_RECORD_BYTES).records
        start = 0
        try:
            for record in records:
                if isinstance(record, Chunk):
                    try:
                        inner = list(breakup_chunk(_bounded_chunk(record), validate_crc=True))
                    except Exception as exc:  # decompression and parsing of damaged bytes: any error
                        why = f': {exc}' if isinstance(exc, ValueError) else ''  # our own bounds say what
                        report.damage.append(f'chunk at offset {start} is damaged ({type(exc).__name__}{why}): skipped')
                        inner = []
                else:
                    inner = [record]
                for rec in inner:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Statistics):
                        report.announced = rec.message_count
                    elif isinstance(rec, Message):
                        item = _message(rec, channels, schemas, decoders, factory, decoded)
                        if item is None:
                            report.skipped_messages += 1
                            continue
                        report.messages += 1
                        yield item
                    elif isinstance(rec, Footer):
                        report.complete = not report.damage
                start = stream.offset
        except Exception as exc:  # the record framing itself is damaged or cut: nothing after it can be read
            if not isinstance(exc, EOFError) and type(exc).__name__ != 'EndOfFile':
                report.damage.append(f'unreadable from offset {start} on ({type(exc).__name__}): the rest is lost')


def _message(rec, channels, schemas, decoders, factory, decoded):
    channel = channels.get(rec.channel_id)
    schema = schemas.get(channel.schema_id) if channel is not None else None
    if channel is None or schema is None:
        return None
    msg = None
    if decoded is True or (callable(decoded) and decoded(channel.topic, rec.data)):
        try:
            if channel.id not in decoders:
                decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
            msg = decoders[channel.id](rec.data)  # hostile bytes: the decoder may raise anything
        except Exception:
            return None
    return channel.topic, schema.name, rec.log_time, rec.data, msg


def _iter_raw(
    path: pathlib.Path,
    *,
    allow_truncated: bool,
    decoded=False,
    expected: int | None = None,
    reports: list[FileRead] | None = None,
):
    """One storage file's messages. Unless ``allow_truncated``, a file that is cut short, damaged,
    or short of the messages announced (by its summary or by metadata.yaml: ``expected``) raises
    :class:`BagError` once read, naming what is wrong and where."""
    report = FileRead(pathlib.Path(path))
    if reports is not None:
        reports.append(report)
    for topic, type_name, log_ns, raw, msg in _scan(path, report, decoded):
        yield (topic, type_name, log_ns, raw, msg) if decoded else (topic, type_name, log_ns, raw)
    if expected is not None:
        report.announced = max(report.announced or 0, expected)
    problems = report.problems()
    if expected is not None and report.messages >= expected and not report.damage and not report.skipped_messages:
        problems = []  # cut short, but metadata.yaml counted it as it is: a recorder that was restarted
    if problems and not allow_truncated:
        raise BagError(
            f'{path} is truncated or damaged: '
            + '; '.join(problems)
            + '; read it with allow_truncated (replay --allow-truncated) to get what is readable'
        )


def read_messages(
    bag: pathlib.Path,
    topics: list[str] | None = None,
    *,
    allow_truncated: bool = False,
    reports: list[FileRead] | None = None,
    decode_if=None,
):
    """Yields (topic, type_name, log_time_ns, decoded message, raw cdr) from a bag folder (every
    storage file, in order) or one .mcap file.

    Raises :class:`BagError` for a missing or non-MCAP file, for a bad metadata.yaml, and for a
    file cut short or damaged, unless ``allow_truncated``: then it reads what is readable, skipping
    damaged chunks. A storage file that metadata.yaml lists is read as far as it goes when the
    metadata counted it so (a recorder that was restarted left it short). ``reports`` receives one
    :class:`FileRead` per file: what was read, skipped, and announced. ``decode_if(topic, cdr)``,
    if given, says which messages to decode: the others come with None for the message (a reader
    bounds what a hostile bag costs it before it pays for decoding).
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
        for topic, type_name, log_ns, raw, msg in _iter_raw(
            path, allow_truncated=allow_truncated, decoded=decode_if or True, expected=expected, reports=reports
        ):
            if wanted is None or topic in wanted:
                yield topic, type_name, log_ns, msg, raw
