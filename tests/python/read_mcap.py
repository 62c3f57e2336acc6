"""Decodes every message of an MCAP recording with the PyPI `mcap` + `mcap-ros2-support`
readers (schemas from the file itself, no ROS install) and prints JSON.

usage: read_mcap.py FILE [indexed|stream]
  indexed: the normal reader (uses the summary section);
  stream:  reads front to back without the summary (a file whose writer was killed) and
           reports where it stopped.
"""
import sys

from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory

from common import dump, plain

path = sys.argv[1]
mode = sys.argv[2] if len(sys.argv) > 2 else "indexed"
out = {"messages": [], "error": None, "summary": None}
with open(path, "rb") as f:
    if mode == "stream":
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
    else:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        s = reader.get_summary()
        if s is not None and s.statistics is not None:
            out["summary"] = {
                "message_count": s.statistics.message_count,
                "chunk_count": s.statistics.chunk_count,
                "channel_message_counts": {
                    s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()
                },
            }
        if s is not None:
            out["channels"] = {
                c.topic: {
                    "message_encoding": c.message_encoding,
                    "schema": s.schemas[c.schema_id].name,
                    "schema_encoding": s.schemas[c.schema_id].encoding,
                }
                for c in s.channels.values()
            }
            out["compression"] = sorted({ci.compression for ci in s.chunk_indexes})
        out["metadata"] = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        out["profile"] = reader.get_header().profile
    try:
        # in file order: a time-ordered read of a stream would first read it to the end
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            log_time_order=(mode != "stream")
        ):
            out["messages"].append({
                "topic": channel.topic,
                "type": schema.name,
                "sequence": message.sequence,
                "log_time": message.log_time,
                "msg": plain(decoded),
            })
    except Exception as e:  # noqa: BLE001 - a cut file ends in an error; report it
        if mode != "stream":
            raise
        out["error"] = f"{type(e).__name__}: {e}"
dump(out)
