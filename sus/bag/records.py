"""Scanning an MCAP file record by record, so that damage is found with its byte offset.

Unlike mcap's StreamReader this checks each record's length against the file size before
reading it (a cut-off record is never parsed as a short one), the CRC of each chunk, and
the summary and footer that seeking readers rely on. ``salvage`` reads on past damage, for
sus.bag.repair.
"""

import contextlib
import io
import mmap
import os
import struct
import zlib
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import get_chunk_data_stream

from sus.bag.errors import DamagedFile

MAGIC = b'\x89MCAP0\r\n'
_PREFIX = struct.Struct('<BQ')
#: The footer record: prefix, summary start, summary offset start, summary CRC.
_FOOTER = struct.Struct('<BQQQI')
_CHUNK_OPCODE = bytes([Opcode.CHUNK])

# Records of the data section worth keeping; indexes and the summary are rebuilt on write.
_READERS = {
    Opcode.HEADER: lambda s, n: Header.read(s),
    Opcode.SCHEMA: lambda s, n: Schema.read(s),
    Opcode.CHANNEL: lambda s, n: Channel.read(s),
    Opcode.MESSAGE: Message.read,
    Opcode.CHUNK: lambda s, n: Chunk.read(s),
    Opcode.METADATA: lambda s, n: Metadata.read(s),
    Opcode.ATTACHMENT: lambda s, n: Attachment.read(s),
    Opcode.DATA_END: lambda s, n: DataEnd.read(s),
    Opcode.FOOTER: lambda s, n: Footer.read(s),
}


def scan(path):
    """Yield ``(offset, record)`` of the data section of ``path`` in file order.

    Chunks are opened: their schemas, channels and messages are yielded with the chunk's
    offset. Stops after DataEnd (the summary after it is derived data, but checked: readers
    that seek, mcap's and rosbags', need it whole).

    Raises
    ------
    DamagedFile
        At the first record that is cut off, unreadable, or fails its CRC, when the file
        ends without DataEnd, or when its summary or footer is damaged; every record before
        it has been yielded.
    """
    with _mapped(path) as (path, data):
        offset = len(MAGIC)
        while True:
            records, end = _records_at(path, data, offset)
            for record in records:
                yield offset, record
            if end is None:
                return
            offset = end


def salvage(path):
    """Yield ``(offset, record)`` as scan does, reading on past damage to the end.

    A damaged record is skipped and reading resumes at the next chunk that reads whole
    (its CRC and every record in it good), which also finds the framing again where a cut
    or a flipped length lost it. Each stretch skipped is yielded as ``(resumed,
    DamagedFile)``, ``resumed`` the offset where reading resumed, None where it did not.
    """
    with _mapped(path) as (path, data):
        offset = len(MAGIC)
        while offset is not None:
            try:
                records, end = _records_at(path, data, offset)
            except DamagedFile as error:
                offset = _next_whole_chunk(path, data, offset + 1)
                yield offset, error
                continue
            for record in records:
                yield offset, record
            offset = end


@contextlib.contextmanager
def _mapped(path):
    """(path, the file's bytes mapped to memory), after checking its magic."""
    path = Path(path)
    with open(path, 'rb') as stream:
        if os.fstat(stream.fileno()).st_size < len(MAGIC) or stream.read(len(MAGIC)) != MAGIC:
            raise DamagedFile(path, 0, 'not an MCAP file (bad magic)')
        with mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ) as data:
            yield path, data


def _records_at(path, data, offset):
    """(the records of the record at ``offset``, a chunk's opened, and the offset of the
    next one, None after DataEnd); DamagedFile if it is damaged."""
    size = len(data)
    if offset + _PREFIX.size > size:
        raise DamagedFile(path, offset, 'file ends without a DataEnd record (writer killed?)'
                          if offset == size else 'truncated record')
    opcode, length = _PREFIX.unpack_from(data, offset)
    if length > size - offset - _PREFIX.size:
        raise DamagedFile(path, offset, f'truncated record (opcode 0x{opcode:02x}, '
                          f'{length} bytes, file size {size})')
    end = offset + _PREFIX.size + length
    record = _parse(path, offset, opcode, data[offset + _PREFIX.size:end])
    if isinstance(record, Chunk):
        return _open_chunk(path, offset, record), end
    if isinstance(record, DataEnd):
        _check_summary(path, data, end)
        return [record], None
    return [record] if record is not None else [], end


def _next_whole_chunk(path, data, start):
    """Offset of the first chunk at or after ``start`` that reads whole, None if none."""
    offset = data.find(_CHUNK_OPCODE, start)
    while offset >= 0:
        with contextlib.suppress(DamagedFile):
            if _records_at(path, data, offset)[0]:
                return offset
        offset = data.find(_CHUNK_OPCODE, offset + 1)
    return None


def _check_summary(path, data, start):
    """DamagedFile unless the summary from ``start`` (just after DataEnd), the footer and
    the closing magic are whole: mcap's and rosbags' readers seek by them."""
    footer = len(data) - len(MAGIC) - _FOOTER.size
    whole = footer >= start and data[-len(MAGIC):] == MAGIC
    if whole:
        opcode, length, summary_start, _, crc = _FOOTER.unpack_from(data, footer)
        whole = (opcode == Opcode.FOOTER and length == _FOOTER.size - _PREFIX.size
                 and summary_start in (0, start) and (summary_start or footer == start))
        if whole and summary_start and crc:
            whole = zlib.crc32(data[summary_start:len(data) - len(MAGIC) - 4]) == crc
    if not whole:
        raise DamagedFile(path, start, 'damaged summary or footer (what readers seek by)')


def _parse(path, offset, opcode, body):
    reader = _READERS.get(opcode)
    if reader is None:
        return None
    try:
        return reader(ReadDataStream(io.BytesIO(body)), len(body))
    except Exception as error:  # any parse failure of a damaged record
        raise DamagedFile(path, offset, f'unreadable record (opcode 0x{opcode:02x}: '
                          f'{type(error).__name__})') from None


def _open_chunk(path, offset, chunk):
    try:
        stream, length = get_chunk_data_stream(chunk, validate_crc=False)
        data = stream.read(length) if length else b''
    except Exception as error:
        raise DamagedFile(path, offset, f'undecodable chunk ({type(error).__name__})') from None
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise DamagedFile(path, offset, 'chunk fails its CRC')
    records = []
    position = 0
    while position < len(data):
        if position + _PREFIX.size > len(data):
            raise DamagedFile(path, offset, 'chunk with a cut record')
        opcode, length = _PREFIX.unpack_from(data, position)
        position += _PREFIX.size
        if position + length > len(data):
            raise DamagedFile(path, offset, 'chunk with a cut record')
        record = _parse(path, offset, opcode, data[position:position + length])
        if record is not None:
            records.append(record)
        position += length
    return records

