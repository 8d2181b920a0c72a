"""``abs-mj recover BROKEN.mcap FIXED.mcap``: every record of a damaged or truncated MCAP file
that can still be read, rewritten into a complete file, and an account of what was lost."""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from abs_mj.errors import LogFileError, UsageError


@dataclass
class Recovery:
    """What ``recover`` kept and lost (sizes in bytes)."""

    source: str
    target: str
    size: int = 0
    read_to: int = 0
    """Offset of the end of the last record that could be read."""
    had_footer: bool = False
    messages: Counter[str] = field(default_factory=Counter)
    """Messages kept per topic."""
    chunks_kept: int = 0
    chunks_damaged: int = 0
    metadata: int = 0
    attachments: int = 0
    stopped_by: str = ""
    """Why reading stopped before the end ("" when the file was read to its footer)."""

    def text(self) -> str:
        lost = self.size - self.read_to
        lines = [
            f"recovered {sum(self.messages.values())} messages on {len(self.messages)} topics, "
            f"{self.metadata} metadata and {self.attachments} attachment records from {self.source} "
            f"into {self.target}"
        ]
        for topic, n in sorted(self.messages.items()):
            lines.append(f"  {topic:24s} {n} messages")
        if self.had_footer and not self.chunks_damaged:
            lines.append("nothing was lost: the file was complete")
        else:
            if lost:
                lines.append(
                    f"lost: the last {lost} of {self.size} bytes could not be read "
                    f"({self.stopped_by or 'cut off'})"
                )
            if self.chunks_damaged:
                lines.append(
                    f"lost: {self.chunks_damaged} damaged chunk(s) of "
                    f"{self.chunks_damaged + self.chunks_kept} (CRC or compression errors)"
                )
            if not self.had_footer:
                lines.append("the summary and footer were missing and have been rebuilt")
        if "/metrics" not in self.messages:
            lines.append(
                "the run's result (/metrics) is not in the readable part: the run did not "
                "finish writing it"
            )
        return "\n".join(lines)


def recover(source: str | os.PathLike, target: str | os.PathLike) -> Recovery:
    """Read ``source`` record by record (chunks whose CRC or compression fails are dropped, the
    rest kept) until it ends or cannot be read further; write what was read to ``target``."""
    src, dst = Path(source), Path(target)
    if src.resolve() == dst.resolve():
        raise UsageError(f"recover: the output must be another file than {src}")
    out = Recovery(str(src), str(dst), size=src.stat().st_size)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with src.open("rb") as fh, dst.open("wb") as target_fh:
        writer = Writer(target_fh, compression=CompressionType.ZSTD)
        started = False
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}

        def start(profile: str = "", library: str = "abs-mj recover") -> None:
            nonlocal started
            if not started:
                writer.start(profile=profile, library=library)
                started = True

        def add(record: object) -> None:
            if isinstance(record, Schema):
                if record.id not in schema_ids:
                    schemas[record.id] = record
                    schema_ids[record.id] = writer.register_schema(
                        record.name, record.encoding, record.data
                    )
            elif isinstance(record, Channel):
                if record.id not in channel_ids:
                    channels[record.id] = record
                    sid = schema_ids.get(record.schema_id, 0)
                    channel_ids[record.id] = writer.register_channel(
                        record.topic, record.message_encoding, sid, dict(record.metadata)
                    )
            elif isinstance(record, Message):
                cid = channel_ids.get(record.channel_id)
                if cid is None:
                    return  # its channel record was lost: the message cannot be read
                writer.add_message(
                    cid, record.log_time, record.data, record.publish_time, record.sequence
                )
                out.messages[channels[record.channel_id].topic] += 1

        reader = StreamReader(fh, emit_chunks=True, validate_crcs=True, skip_magic=False)
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception as exc:  # noqa: BLE001  (whatever stops the reader ends the readable part)
                out.stopped_by = (
                    f"{type(exc).__name__}: {exc}"
                    if str(exc)
                    else f"{type(exc).__name__}: the file ends inside a record"
                )[:200]
                break
            out.read_to = fh.tell()
            if isinstance(record, Header):
                start(record.profile, record.library)
            elif isinstance(record, Footer):
                out.had_footer = True
            elif isinstance(record, Chunk):
                start()
                try:
                    inner = list(breakup_chunk(record, validate_crc=True))
                except Exception:  # noqa: BLE001  (a damaged chunk is dropped, not fatal)
                    out.chunks_damaged += 1
                    continue
                out.chunks_kept += 1
                for r in inner:
                    add(r)
            elif isinstance(record, (Schema, Channel, Message)):
                start()
                add(record)
            elif isinstance(record, Metadata):
                start()
                writer.add_metadata(record.name, dict(record.metadata))
                out.metadata += 1
            elif isinstance(record, Attachment):
                start()
                writer.add_attachment(
                    record.create_time, record.log_time, record.name, record.media_type, record.data
                )
                out.attachments += 1
        if not started:
            target_fh.close()
            dst.unlink()
            raise LogFileError(str(src), f"not an MCAP file, nothing to recover ({out.stopped_by})")
        writer.finish()
    if out.had_footer:
        out.read_to = out.size
    return out
