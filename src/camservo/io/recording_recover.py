"""Salvage a recording that was killed before it could finish.

A killed Recorder leaves a bag directory with a truncated .mcap and no metadata.yaml.
Everything the Recorder flushed is a run of complete MCAP records (schemas and channels
live inside the first chunk); the tail may be a torn record. We find the end of the last
complete top-level record, stream the records before it with the `mcap` library, and
rewrite them as a proper bag with rosbags' Writer.

The original is never lost: it is renamed `*.mcap.partial` first, the new bag is written
in a scratch directory inside the bag, moved in with metadata.yaml last (its presence
marks a finished bag), and only then is the partial file deleted. A recovery that is
itself interrupted restarts from the `.partial` file. The clock offset (recording_format)
comes from the MCAP metadata record the Recorder writes first; a recording made before it
had one gets offset 0, as it was stamped.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from mcap.records import Channel, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from camservo.errors import CamservoError
from camservo.io.recording_format import (
    CLOCK_METADATA_NAME,
    CLOCK_OFFSET_KEY,
    FRAME_INDEX_FILENAME,
    IMAGE_TOPIC,
    METADATA_FILENAME,
    add_standard_connections,
    camservo_typestore,
    new_bag_writer,
    write_frame_index,
)

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

MCAP_MAGIC = b"\x89MCAP0\r\n"
PARTIAL_SUFFIX = ".partial"
SCRATCH_DIRNAME = ".recovering"
_OP_FOOTER = 0x02
_RECORD_HEAD = struct.Struct("<BQ")


def recover_recording(path: Path) -> int:
    """Turn an unfinished (killed) recording at path into a finished one.

    Returns the number of messages salvaged (all topics). Raises CamservoError when path
    is not an unfinished recording, its .mcap is not an MCAP file, or a live Recorder is
    still writing it.
    """
    path = Path(path)
    if not path.is_dir():
        raise CamservoError(f"{path}: not a recording directory, cannot recover it")
    if (path / METADATA_FILENAME).exists():
        raise CamservoError(f"{path}: already a finished recording, nothing to recover")
    found = _find_source(path)
    try:
        f = found.open("rb")
    except OSError as exc:
        raise CamservoError(f"{path}: cannot read {found.name} ({exc.strerror})") from exc
    with f:
        if not try_lock_exclusive(f):
            raise CamservoError(f"{path}: still being recorded, cannot recover it yet")
        source = _claim(found, f, path)
        count = _rewrite_into_place(f, source, path)
    with contextlib.suppress(OSError):  # the bag is whole; a leftover .partial is harmless
        source.unlink()
    return count


def try_lock_exclusive(f: BinaryIO) -> bool:
    """Take a non-blocking exclusive flock on f; False when another holder has it.

    A Recorder holds this lock on its .mcap while it writes, and the kernel drops it when
    the process dies, so a locked unfinished recording is a live one, not a killed one.
    Without fcntl (Windows) there is no lock and this always succeeds.
    """
    if fcntl is None:
        return True
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _find_source(path: Path) -> Path:
    """The .mcap to salvage: a *.mcap.partial left by an earlier try, else the one .mcap."""
    partials = sorted(path.glob(f"*.mcap{PARTIAL_SUFFIX}"))
    mcaps = sorted(path.glob("*.mcap"))
    if len(partials) > 1 or (not partials and len(mcaps) > 1):
        raise CamservoError(f"{path}: several .mcap files and no metadata.yaml, cannot recover")
    if partials:
        return partials[0]
    if not mcaps:
        raise CamservoError(f"{path}: not a recording (no metadata.yaml and no .mcap file)")
    return mcaps[0]


def _claim(found: Path, f: BinaryIO, bag: Path) -> Path:
    """Check found is MCAP and rename it *.mcap.partial, so that it is never overwritten."""
    if found.name.endswith(PARTIAL_SUFFIX):
        return found
    head = f.read(len(MCAP_MAGIC))
    if not MCAP_MAGIC.startswith(head):  # a prefix of the magic: killed at once
        raise CamservoError(f"{bag}: {found.name} is not an MCAP file, cannot recover it")
    partial = found.with_name(found.name + PARTIAL_SUFFIX)
    try:
        found.rename(partial)
    except OSError as exc:
        raise CamservoError(f"{bag}: cannot recover, {found.name}: {exc.strerror}") from exc
    return partial


def _rewrite_into_place(f: BinaryIO, source: Path, bag: Path) -> int:
    scratch = bag / SCRATCH_DIRNAME
    try:
        if scratch.exists():
            shutil.rmtree(scratch)
        new_bag = scratch / bag.name
        count = _rewrite(f, new_bag)
        _move_into_place(new_bag, bag)
    except Exception as exc:  # any failure: say so in one line, keep the original
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise CamservoError(f"{bag}: recovery failed ({why}); kept {source.name}") from exc
    shutil.rmtree(scratch, ignore_errors=True)
    return count


def _rewrite(f: BinaryIO, new_bag: Path) -> int:
    """Copy every complete message of f into a new bag; returns the count."""
    new_bag.parent.mkdir(parents=True, exist_ok=True)
    writer = new_bag_writer(new_bag)
    try:
        count, image_stamps_ns = _copy_records(_complete_records(f), writer)
        writer.close()
    except BaseException:
        writer.abort()
        raise
    write_frame_index(new_bag, image_stamps_ns)
    return count


def _copy_records(records: Iterator[McapRecord], writer: Writer) -> tuple[int, list[int]]:
    schemas: dict[int, Schema] = {}
    connections: dict[int, Connection] = {}
    image_ids: set[int] = set()
    image_stamps_ns: list[int] = []
    count = 0
    for record in records:
        if isinstance(record, Metadata) and record.name == CLOCK_METADATA_NAME:
            offset = record.metadata.get(CLOCK_OFFSET_KEY)
            if offset is not None:
                writer.set_custom_data(CLOCK_OFFSET_KEY, offset)
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.id not in connections:
            # Channels repeat in the summary of a file that was in fact complete.
            schema = schemas.get(record.schema_id)
            if schema is None:
                continue
            connections[record.id] = _add_connection(writer, record, schema)
            if record.topic == IMAGE_TOPIC:
                image_ids.add(record.id)
        elif isinstance(record, Message) and record.channel_id in connections:
            writer.write(connections[record.channel_id], record.log_time, record.data)
            count += 1
            if record.channel_id in image_ids:
                image_stamps_ns.append(record.log_time)
    if not connections:
        add_standard_connections(writer)  # killed before the first flush: an empty recording
    return count, image_stamps_ns


def _add_connection(writer: Writer, channel: Channel, schema: Schema) -> Connection:
    msgdef = schema.data.decode()
    return writer.add_connection(
        channel.topic,
        schema.name,
        msgdef=msgdef,
        rihs01=_type_hash(schema.name, schema.encoding, msgdef),
        serialization_format=channel.message_encoding or "cdr",
    )


def _type_hash(msgtype: str, encoding: str, msgdef: str) -> str:
    """The RIHS01 hash of msgtype, from the definition the file itself carries."""
    store = get_typestore(Stores.EMPTY)
    try:
        if encoding == "ros2idl":
            store.register(get_types_from_idl(msgdef))
        else:
            store.register(get_types_from_msg(msgdef, msgtype))
        return store.hash_rihs01(msgtype)
    except Exception:  # an odd definition: fall back to the type we know by that name
        known = camservo_typestore()
        if msgtype in known.fielddefs:
            return known.hash_rihs01(msgtype)
        raise


def _complete_records(f: BinaryIO) -> Iterator[McapRecord]:
    """The records of f up to the end of its last complete top-level record."""
    limit = _complete_prefix_len(f)
    f.seek(0)
    records = iter(StreamReader(_BoundedReader(f, limit), validate_crcs=True).records)
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except Exception:  # EndOfFile at the cut, or a damaged chunk: keep what came before
            return
        yield record


def _complete_prefix_len(f: BinaryIO) -> int:
    """Bytes of f that hold whole records, walking the top-level record headers."""
    size = os.fstat(f.fileno()).st_size
    pos = len(MCAP_MAGIC)
    while pos + _RECORD_HEAD.size <= size:
        f.seek(pos)
        opcode, length = _RECORD_HEAD.unpack(f.read(_RECORD_HEAD.size))
        end = pos + _RECORD_HEAD.size + length
        if end > size:
            break
        pos = end
        if opcode == _OP_FOOTER:
            return min(size, pos + len(MCAP_MAGIC))
    return min(pos, size)


class _BoundedReader:
    """A read-only view of the first limit bytes of a binary file."""

    def __init__(self, f: BinaryIO, limit: int) -> None:
        self._f = f
        self._left = limit

    def read(self, n: int = -1) -> bytes:
        n = self._left if n < 0 else min(n, self._left)
        data = self._f.read(n)
        self._left -= len(data)
        return data


def _move_into_place(new_bag: Path, bag: Path) -> None:
    """Move the rewritten bag's files into bag, metadata.yaml last."""
    names = [p.name for p in new_bag.iterdir() if p.name != METADATA_FILENAME]
    for name in sorted(names, key=lambda n: n == FRAME_INDEX_FILENAME):
        os.replace(new_bag / name, bag / name)
    os.replace(new_bag / METADATA_FILENAME, bag / METADATA_FILENAME)
