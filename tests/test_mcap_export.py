"""The MCAP export's own parts: the bulk message encoder (lossless numbers, the same JSON as the
live server's row-by-row messages) and the chunked file writer (read back with the `mcap`
package's readers, its indexes checked record by record). The export end to end is in
test_recording.py."""

from __future__ import annotations

import json
import struct
from io import BytesIO

import numpy as np
import pyarrow as pa
import pytest
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import MessageIndex

from backend.recording import channels as ch
from backend.recording.mcapfile import McapFile
from backend.recording.schema import GROUPS, MODE_BY_CODE, SIGNALS

AWKWARD = [1e-300, -0.0, 0.0, 1 / 3, 0.1 + 0.2, 5e-324, 2.2250738585072014e-308,
           1.7976931348623157e308, -1.7976931348623157e308, 2.0**53, 2.0**53 + 2, 1e16, 1e21,
           1e22, 123456789012345678.0, -987654321.0, 1.0, 100.0, 1e-7, 0.001, 12345.678,
           float("nan"), float("inf"), float("-inf")]  # fmt: skip


def _bits(x: float) -> int:
    return struct.unpack("<q", struct.pack("<d", x))[0]


def _digits(text: str) -> str:
    """The significant digits of a number's text (no sign, point, exponent, outer zeros)."""
    return text.split("e")[0].lstrip("-").replace(".", "").strip("0")


def test_number_texts_are_lossless_json_with_non_finite_as_null():
    rng = np.random.default_rng(11)
    random_bits = rng.integers(-(2**63), 2**63 - 1, 20_000, dtype=np.int64).view(np.float64)
    values = np.concatenate([np.array(AWKWARD), random_bits, rng.normal(0, 1e3, 5_000)])
    texts = ch.number_texts(values).to_pylist()
    assert len(texts) == len(values)
    assert ch.number_texts(pa.array(values)).to_pylist() == texts  # Arrow input, same text
    for x, text in zip(values.tolist(), texts, strict=True):
        assert text.endswith(",") and text.count(",") == 1, text
        body = text[:-1]
        if not np.isfinite(x):
            assert body == "null"
            continue
        assert _bits(json.loads(body)) == _bits(x), (x, body)  # same bits: -0.0 stays -0.0
        assert _digits(body) == _digits(repr(x)), (x, body)  # shortest: repr's digits
    assert ch.number_texts(np.array([], np.float64)).to_pylist() == []


def _row(rng: np.random.Generator, t: float) -> list[float]:
    row = [t, *rng.normal(0, 10, len(SIGNALS) - 1).tolist()]
    for i, v in enumerate(AWKWARD):
        row[1 + (i * 7) % (len(SIGNALS) - 1)] = v
    return row


@pytest.mark.parametrize("plant", ["vehicle", "ndo-asmc"])
def test_bulk_messages_match_the_live_row_messages(plant):
    """Every group message the export builds for a block equals (as JSON) the live server's
    message of the same row, awkward numbers and non-finite ones included."""
    rng = np.random.default_rng(3)
    n = 40
    rows = [_row(rng, k * 0.01) for k in range(n)]
    rows[5] = [float("nan"), *rows[5][1:]]  # even t_s
    modes = [(k % len(MODE_BY_CODE), (k * 3) % len(MODE_BY_CODE)) for k in range(n)]
    ns = np.array([1_700_000_000_123_456_789 + 10_000_000 * k for k in range(n)], np.int64)
    arr = np.array(rows)
    parts = ch.group_parts(
        4, plant, ns, pa.array([MODE_BY_CODE[d] for d, _ in modes]),
        pa.array([MODE_BY_CODE[h] for _, h in modes]),
        {c: pa.array(arr[:, i]) for i, c in enumerate(SIGNALS)},
    )  # fmt: skip
    assert list(parts) == list(GROUPS)
    bulk = {g: ch.join_parts(p).to_pylist() for g, p in parts.items()}
    for k in range(n):
        live = dict(ch.row_messages(4, int(ns[k]), plant, modes[k], rows[k]))
        for g in GROUPS:
            text = bulk[g][k]
            assert "NaN" not in text and "Infinity" not in text
            got = json.loads(text)
            assert got == json.loads(live[g]), (g, k)  # NaN and inf: null in both
            assert set(got) == set(json.loads(ch.GROUP_SCHEMAS[g][1])["properties"])


def _write(path, chunk_bytes: int) -> list[tuple[int, int, bytes]]:
    """Three channels of uneven messages, written in blocks as the export does (one channel
    after another per block), plus single messages between: (channel, log time, data)."""
    rng = np.random.default_rng(5)
    written = []
    with McapFile(path, chunk_bytes) as f:
        f.metadata("uvms.session", {"id": "s1", "name": "x, y"})
        sid = f.schema("uvms.test", "jsonschema", b'{"type":"object"}')
        chans = [f.channel(t, sid, "json") for t in ("/a", "/b", "/c")]
        single = f.channel("/events", sid, "json")
        t0 = 1_000_000_000_000
        for block in range(6):
            ns = t0 + np.arange(block * 500, (block + 1) * 500, dtype=np.int64) * 10_000_000
            f.messages(single, ns[:1], [b'{"e":%d}' % block])
            written.append((single, int(ns[0]), b'{"e":%d}' % block))
            for c in chans:
                vals = rng.normal(0, 1, len(ns)) * 10.0 ** rng.integers(-5, 5, len(ns))
                pad = pa.array(["x" * int(k) for k in rng.integers(0, 200, len(ns))])
                f.messages(c, ns, ['{"v":', ch.number_texts(vals), '"p":"', pad, '"}'])
                for t, v, p in zip(ns.tolist(), vals.tolist(), pad.to_pylist(), strict=True):
                    written.append((c, t, b'{"v":%s,"p":"%s"}' % (json.dumps(v).encode(),
                                                                    p.encode())))  # fmt: skip
    return written


@pytest.mark.parametrize("chunk_bytes", [1 << 22, 20_000, 1])
def test_mcap_file_reads_back_with_the_mcap_readers(tmp_path, chunk_bytes):
    path = tmp_path / "x.mcap"
    written = _write(path, chunk_bytes)
    want = sorted((c, t, json.dumps(json.loads(d))) for c, t, d in written)
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        got = [(m.channel_id, m.log_time, json.dumps(json.loads(m.data)))
               for _, _, m in reader.iter_messages(log_time_order=True)]  # fmt: skip
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert [t for _, t, _ in got] == sorted(t for _, t, _ in got)
    assert sorted(got) == want
    assert meta == {"uvms.session": {"id": "s1", "name": "x, y"}}
    stats = summary.statistics
    assert stats.message_count == len(written) and stats.channel_count == 4
    assert stats.channel_message_counts == {1: 3000, 2: 3000, 3: 3000, 4: 6}
    assert stats.message_start_time == min(t for _, t, _ in written)
    assert stats.message_end_time == max(t for _, t, _ in written)
    assert stats.chunk_count == len(summary.chunk_indexes)
    if chunk_bytes < 1 << 22:
        assert stats.chunk_count > 10
    with open(path, "rb") as fh:  # the streaming reader, every record in order, CRCs checked
        stream = NonSeekingReader(fh, validate_crcs=True)
        streamed = [(m.channel_id, m.log_time, json.dumps(json.loads(m.data)))
                    for _, _, m in stream.iter_messages()]  # fmt: skip
    assert sorted(streamed) == want
    _check_indexes(path.read_bytes(), summary)


def _check_indexes(blob: bytes, summary) -> None:
    """Each chunk index points at its chunk; each message index entry of a chunk points at a
    message record of that channel and log time; together they cover every message once."""
    dctx = zstandard.ZstdDecompressor()
    for ci in summary.chunk_indexes:
        assert blob[ci.chunk_start_offset] == Opcode.CHUNK
        (length,) = struct.unpack_from("<Q", blob, ci.chunk_start_offset + 1)
        assert ci.chunk_length == 9 + length
        body = ci.chunk_start_offset + 9
        t_lo, t_hi, size, crc, clen = struct.unpack_from("<QQQII", blob, body)
        comp = blob[body + 32 : body + 32 + clen].decode()
        (dlen,) = struct.unpack_from("<Q", blob, body + 32 + clen)
        data = blob[body + 40 + clen : body + 40 + clen + dlen]
        assert comp == ci.compression == "zstd" and dlen == ci.compressed_size
        assert zstandard.get_frame_parameters(data).has_checksum  # integrity without the CRC
        raw = dctx.decompress(data)
        assert len(raw) == size == ci.uncompressed_size and crc == 0
        seen = set()
        times = []
        for channel, offset in ci.message_index_offsets.items():
            assert blob[offset] == Opcode.MESSAGE_INDEX
            stream = ReadDataStream(BytesIO(blob[offset + 9 :]))
            index = MessageIndex.read(stream)
            assert index.channel_id == channel
            assert [t for t, _ in index.records] == sorted(t for t, _ in index.records)
            for t, off in index.records:
                op, _, chan, _, log_time = struct.unpack_from("<BQHIQ", raw, off)
                assert (op, chan, log_time) == (Opcode.MESSAGE, channel, t)
                seen.add(off)
                times.append(t)
        # every record of the chunk is a message, and each is indexed
        offsets, pos = set(), 0
        while pos < len(raw):
            offsets.add(pos)
            pos += 9 + struct.unpack_from("<Q", raw, pos + 1)[0]
        assert pos == len(raw) and seen == offsets
        assert (min(times), max(times)) == (t_lo, t_hi) == (ci.message_start_time,
                                                            ci.message_end_time)  # fmt: skip
        first = min(ci.message_index_offsets.values())
        assert first == ci.chunk_start_offset + ci.chunk_length


def test_mcap_file_refuses_what_would_make_a_bad_file(tmp_path):
    with McapFile(tmp_path / "x.mcap") as f:
        sid = f.schema("s", "jsonschema", b"{}")
        c = f.channel("/a", sid, "json")
        with pytest.raises(ValueError, match="3 items"):
            f.messages(c, np.arange(2), [pa.array(["a", "b", "c"])])
        with pytest.raises(ValueError, match="null"):
            f.messages(c, np.arange(2), [pa.array(["a", None])])
        f.messages(c, np.arange(2), ["{}"])
        for call in (lambda: f.metadata("m", {}), lambda: f.channel("/b", sid, "json"),
                     lambda: f.schema("t", "jsonschema", b"{}")):  # fmt: skip
            with pytest.raises(RuntimeError, match="before the first message"):
                call()
    with open(tmp_path / "x.mcap", "rb") as fh:
        assert [m.data for _, _, m in make_reader(fh).iter_messages()] == [b"{}", b"{}"]
