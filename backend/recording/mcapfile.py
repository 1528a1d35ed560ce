"""An MCAP file writer for bulk exports: messages arrive a channel's many at once (their log
times and the Arrow arrays their payloads are concatenated from) and become Message records in
one vectorised pass, instead of one writer call per message.

Why not a library's writer: foxglove-sdk's `Channel.log` and the `mcap` package's
`Writer.add_message` take one message per call (measured: ~3 µs each with zstd, ~4.4 µs
uncompressed), and a one-hour session at 100 Hz has ~2.9 M messages. Every record other than Message
and MessageIndex (header, schemas, channels, metadata, chunks, their indexes, statistics,
summary offsets, footer) is serialised by the `mcap` package's own record classes.

Layout (MCAP v0 spec): magic, Header, the Schema and Channel records, Metadata, then chunks of
`chunk_bytes` uncompressed records (zstd), each followed by one MessageIndex per channel in it;
DataEnd; a summary repeating schemas and channels, Statistics, ChunkIndex and MetadataIndex
records, SummaryOffsets; Footer; magic. A chunk's records are in the order given (each
channel's in log-time order, channels one after another): readers merge by log time with the
message indexes. Chunks are compressed on one worker thread while the caller builds the next
messages; at most `_PENDING` chunks wait, so memory stays a few chunks whatever the length.
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict, deque
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import BinaryIO

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
LIBRARY = "uvms-console"
# zstd level 1 with longer matches and a smaller hash table: on these JSON messages ~15 % faster
# than plain level 1 and slightly smaller, and half the time of level 3 (the libraries' default)
# for a smaller file (4.1x instead of 3.6x); frames carry a checksum of their content
ZSTD = zstandard.ZstdCompressionParameters.from_level(1, min_match=7, hash_log=12,
                                                      write_checksum=True)  # fmt: skip
_PENDING = 2  # chunks compressed or waiting for the worker
_MSG_HEAD = np.dtype([("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"),
                      ("log_time", "<u8"), ("publish_time", "<u8")])  # fmt: skip
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


class McapFile:
    """`schema`, `channel` and `metadata` first, then `messages` (any number of calls), then
    `close` (writes the summary). Not thread-safe: one caller."""

    def __init__(self, path: Path | str, chunk_bytes: int = 4 * 1024 * 1024) -> None:
        self._f: BinaryIO = open(path, "wb")  # noqa: SIM115 - closed by close()
        self._chunk_bytes = chunk_bytes
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._metadata: list[MetadataIndex] = []
        self._chunk_index: list[ChunkIndex] = []
        self._counts: dict[int, int] = defaultdict(int)
        self._t_min: int | None = None
        self._t_max = 0
        # the chunk being filled: (channel, log times, record offsets, records) pieces
        self._pieces: list[tuple[int, np.ndarray, np.ndarray, memoryview]] = []
        self._filled = 0
        self._zstd = zstandard.ZstdCompressor(compression_params=ZSTD)
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="mcap-zstd")
        self._jobs: deque[Future[None]] = deque()
        self._closed = False
        self._f.write(MAGIC)
        self._record(Header(profile="", library=LIBRARY))

    # records outside chunks ------------------------------------------------------------
    def _record(self, record: object) -> tuple[int, int]:
        """Serialise `record` with the mcap package and write it: (offset, length)."""
        b = RecordBuilder()
        record.write(b)  # type: ignore[attr-defined]
        data = b.end()
        offset = self._f.tell()
        self._f.write(data)
        return offset, len(data)

    def _before_messages(self, what: str) -> None:
        if self._counts:
            raise RuntimeError(f"mcap: {what} goes before the first message")

    def schema(self, name: str, encoding: str, data: bytes) -> int:
        self._before_messages("a schema")
        s = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(s)
        self._record(s)
        return s.id

    def channel(self, topic: str, schema_id: int, message_encoding: str) -> int:
        self._before_messages("a channel")
        c = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                    schema_id=schema_id, metadata={})  # fmt: skip
        self._channels.append(c)
        self._record(c)
        return c.id

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._before_messages("metadata")
        offset, length = self._record(Metadata(name=name, metadata=values))
        self._metadata.append(MetadataIndex(offset=offset, length=length, name=name))

    # messages ---------------------------------------------------------------------------
    def messages(
        self, channel: int, log_time: np.ndarray, parts: Sequence[pa.Array | str | bytes]
    ) -> None:
        """One channel's messages, log times `log_time` (int64 ns, non-decreasing): message i
        is the concatenation of item i of every part that is an array (binary or string, no
        nulls, as long as `log_time`) and of the parts that are text (the same in every
        message). Parts rather than whole messages: the records (head + payload) are then
        built in one pass."""
        n = len(log_time)
        if not n:
            return
        log_time = np.ascontiguousarray(log_time, dtype=np.int64)
        sizes = np.zeros(n, np.int64)
        args: list[pa.Array | pa.Scalar] = []
        for p in parts:
            if isinstance(p, str | bytes):
                b = p.encode() if isinstance(p, str) else p
                sizes += len(b)
                args.append(pa.scalar(b, pa.binary()))
                continue
            if len(p) != n or p.null_count:
                raise ValueError(f"mcap: a part of {len(p)} items ({p.null_count} null) "
                                 f"for {n} log times")  # fmt: skip
            sizes += pc.binary_length(p).to_numpy()
            args.append(p.cast(pa.binary()))
        head = np.zeros(n, _MSG_HEAD)
        head["op"] = Opcode.MESSAGE
        head["len"] = sizes + (_MSG_HEAD.itemsize - 9)  # record length after opcode and length
        head["channel"] = channel
        head["log_time"] = head["publish_time"] = log_time
        heads = pa.FixedSizeBinaryArray.from_buffers(
            pa.binary(_MSG_HEAD.itemsize), n, [None, pa.py_buffer(head)]
        )
        records = pc.binary_join_element_wise(heads.cast(pa.binary()), *args, b"")
        roffs = np.frombuffer(records.buffers()[1], np.int32, n + 1, records.offset * 4)
        data = memoryview(records.buffers()[2])[roffs[0] : roffs[-1]]
        starts = (roffs - roffs[0]).astype(np.int64)
        self._counts[channel] += n
        first, last = int(log_time[0]), int(log_time[-1])
        self._t_min = first if self._t_min is None else min(self._t_min, first)
        self._t_max = max(self._t_max, last)
        lo = 0
        while lo < n:
            room = self._chunk_bytes - self._filled
            # as many whole records as fit in the chunk (at least one)
            hi = max(lo + 1, int(np.searchsorted(starts, starts[lo] + room, "right")) - 1)
            hi = min(hi, n)
            piece = data[starts[lo] : starts[hi]]
            self._pieces.append((channel, log_time[lo:hi], starts[lo:hi] - starts[lo], piece))
            self._filled += len(piece)
            lo = hi
            if self._filled >= self._chunk_bytes:
                self._flush_chunk()

    def _flush_chunk(self) -> None:
        if not self._pieces:
            return
        pieces, self._pieces, self._filled = self._pieces, [], 0
        while len(self._jobs) >= _PENDING:
            self._jobs.popleft().result()
        self._jobs.append(self._pool.submit(self._write_chunk, pieces))

    def _write_chunk(self, pieces: list[tuple[int, np.ndarray, np.ndarray, memoryview]]) -> None:
        """On the worker, in submission order: compress, write the chunk and its indexes."""
        raw = b"".join(p[3] for p in pieces)
        t_lo = min(int(p[1].min()) for p in pieces)
        t_hi = max(int(p[1].max()) for p in pieces)
        # no CRC-32 (0: "not computed", ~20 % of the worker's time): the zstd frame carries
        # its own checksum of the content, which every decoder checks
        chunk = Chunk(compression="zstd", data=self._zstd.compress(raw),
                      message_start_time=t_lo, message_end_time=t_hi,
                      uncompressed_crc=0, uncompressed_size=len(raw))  # fmt: skip
        start, length = self._record(chunk)
        # message indexes: one per channel, entries in the order written (log-time order)
        by_channel: dict[int, list[np.ndarray]] = defaultdict(list)
        base = 0
        for ch, times, starts, piece in pieces:
            entries = np.empty(len(times), _INDEX_ENTRY)
            entries["log_time"] = times
            entries["offset"] = starts + base
            by_channel[ch].append(entries)
            base += len(piece)
        index_start = self._f.tell()
        offsets = {}
        for ch, parts in by_channel.items():
            entries = np.concatenate(parts)
            offsets[ch] = self._f.tell()
            self._f.write(struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + entries.nbytes, ch,
                                      entries.nbytes))  # fmt: skip
            self._f.write(entries.tobytes())
        self._chunk_index.append(
            ChunkIndex(message_start_time=t_lo, message_end_time=t_hi, chunk_start_offset=start,
                       chunk_length=length, message_index_offsets=offsets,
                       message_index_length=self._f.tell() - index_start, compression="zstd",
                       compressed_size=len(chunk.data), uncompressed_size=len(raw))
        )  # fmt: skip

    # the end ----------------------------------------------------------------------------
    def close(self) -> None:
        """Write the last chunk and the summary, close the file."""
        if self._closed:
            return
        self._closed = True
        try:
            self._flush_chunk()
            while self._jobs:
                self._jobs.popleft().result()
            self._record(DataEnd(data_section_crc=0))
            self._summary()
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._f.close()

    def _summary(self) -> None:
        summary_start = self._f.tell()
        b = RecordBuilder()
        offsets: list[SummaryOffset] = []
        stats = Statistics(
            message_count=sum(self._counts.values()), schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0,
            metadata_count=len(self._metadata), chunk_count=len(self._chunk_index),
            message_start_time=self._t_min or 0, message_end_time=self._t_max,
            channel_message_counts=dict(self._counts),
        )  # fmt: skip
        groups = ((Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels),
                  (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, self._chunk_index),
                  (Opcode.METADATA_INDEX, self._metadata))  # fmt: skip
        for opcode, records in groups:
            if not records:
                continue
            begin = b.count
            for r in records:
                r.write(b)  # type: ignore[attr-defined]
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=b.count - begin))  # fmt: skip
        offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        summary = b.end()
        self._f.write(summary)
        # the footer's CRC covers the summary and the footer's fields before the CRC
        fields = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start)
        crc = zlib.crc32(fields, zlib.crc32(summary))
        self._record(Footer(summary_start=summary_start, summary_offset_start=offset_start,
                            summary_crc=crc))  # fmt: skip
        self._f.write(MAGIC)

    def __enter__(self) -> McapFile:
        return self

    def __exit__(self, kind: object, *exc: object) -> None:
        if kind is None:
            self.close()
        else:  # no summary for a file the caller is about to discard
            self._closed = True
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._f.close()
