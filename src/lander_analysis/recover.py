"""The ``recover`` command: a recording cut short (its recorder killed) rewritten as a complete
MCAP file.

    python -m lander_analysis recover RUN.mcap [-o OUT]

A recorder killed with SIGKILL leaves a file without its summary and footer: the project's
reader (:mod:`lander_analysis.recording`) reads it as a stream, but the plain ``mcap`` reader,
ROS 2's and ``rosbags`` need the summary. This command reads the cut file record by record up to
the first one that is incomplete or corrupt (its chunks' checksums are checked), and writes every
schema, channel, message (log and publish times and sequence numbers kept), attachment and
metadata record before it into a new file with a full summary (statistics, chunk and message
indexes). What is lost is what the file no longer holds: at most the chunk that was being written
(the recorder closes a chunk every ``max_chunk_age_s``, 1 s by default). The input is never
changed; the output is written beside it as ``RUN.recovered.mcap`` unless ``-o`` names another
file. A complete file can be recovered too: the copy holds the same messages.

Exit status: 0 when a file was written, 2 when the input is missing, not MCAP, or the output
would overwrite it.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

from mcap.records import (
    Attachment,
    Channel,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from lander_analysis.recording import MCAP_MAGIC, RecordingError

#: Library string written into the header of a recovered file.
LIBRARY = "lander_analysis.recover"

#: Largest record accepted from a cut file, bytes: a cut can leave a length field that claims
#: gigabytes; a real record of this project is at most a chunk (64 KiB by default).
RECORD_SIZE_LIMIT = 256 << 20

#: Chunk size of the recovered file, bytes.
CHUNK_SIZE = 1 << 20


@dataclass
class Recovery:
    """What :func:`recover` read and wrote."""

    source: Path
    output: Path
    schemas: int = 0
    channels: int = 0
    messages: int = 0
    attachments: int = 0
    metadata: int = 0
    complete: bool = False  # the source had its footer (it was finished)
    bytes_read: int = 0  # end of the last complete record of the source
    source_bytes: int = 0
    stopped: str = ""  # why reading stopped before the end ("" when it reached the footer)

    def describe(self) -> str:
        state = (
            "the source was complete"
            if self.complete
            else f"the source was cut: read {self.bytes_read} of {self.source_bytes} bytes "
            f"({self.stopped or 'no footer'})"
        )
        return (
            f"recovered {self.messages} messages on {self.channels} channels "
            f"({self.schemas} schemas, {self.attachments} attachments, {self.metadata} metadata) "
            f"into {self.output}; {state}"
        )


def default_output(source: str | Path) -> Path:
    source = Path(source)
    return source.with_name(f"{source.stem}.recovered.mcap")


def recover(source: str | Path, output: str | Path | None = None) -> Recovery:
    """Write every complete record of ``source`` into ``output`` as a finished MCAP file.

    Raises :class:`~lander_analysis.recording.RecordingError` when ``source`` is missing or not
    MCAP, or ``output`` is ``source``.
    """
    source = Path(source)
    output = Path(output) if output is not None else default_output(source)
    if not source.is_file():
        raise RecordingError(f"{source}: no such file")
    with open(source, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise RecordingError(f"{source}: not an MCAP file (bad magic bytes)")
    if output.resolve() == source.resolve():
        raise RecordingError(f"{output}: the output must not be the recording itself")
    result = Recovery(source, output, source_bytes=source.stat().st_size)
    output.parent.mkdir(parents=True, exist_ok=True)
    partial = output.with_name(output.name + ".part")
    try:
        with open(source, "rb") as f, open(partial, "wb") as out:
            _copy(f, Writer(out, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD), result)
        os.replace(partial, output)
    finally:
        partial.unlink(missing_ok=True)
    return result


def _copy(f, writer: Writer, result: Recovery) -> None:
    """Copy the records of ``f`` into ``writer`` up to the first bad one; finish the writer."""
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    started = False
    reader = StreamReader(f, validate_crcs=True, record_size_limit=RECORD_SIZE_LIMIT)
    try:
        for record in reader.records:
            if isinstance(record, Header):
                writer.start(profile=record.profile, library=LIBRARY)
                started = True
            elif not started:
                raise ValueError("no header record first")
            elif isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
                result.schemas += 1
            elif isinstance(record, Channel) and record.id not in channel_ids:
                schema_id = schema_ids.get(record.schema_id, 0) if record.schema_id else 0
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_id, dict(record.metadata)
                )
                result.channels += 1
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(
                    channel_ids[record.channel_id],
                    log_time=record.log_time,
                    data=record.data,
                    publish_time=record.publish_time,
                    sequence=record.sequence,
                )
                result.messages += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time, record.log_time, record.name, record.media_type,
                    record.data,
                )  # fmt: skip
                result.attachments += 1
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
                result.metadata += 1
            elif isinstance(record, Footer):
                result.complete = True
            result.bytes_read = f.tell()
    except Exception as exc:  # noqa: BLE001 - the cut: any incomplete or corrupt record
        result.stopped = f"{type(exc).__name__}: {exc}"[:200]
    if not started:
        raise RecordingError(f"{result.source}: no readable MCAP header")
    writer.finish()


def main(args) -> int:
    """The ``recover`` subcommand of ``python -m lander_analysis`` (parsed by report.py)."""
    try:
        result = recover(args.recording, args.output)
    except (RecordingError, OSError) as exc:
        print(f"lander_analysis: error: {exc}", file=sys.stderr)
        return 2
    print(result.describe())
    return 0
