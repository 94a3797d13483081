#!/usr/bin/env python3
"""Independent check of Splash shard logs: read each MCAP file with the Python `mcap` reader
(through its summary and indexes, as a viewer does), decode every message of every channel
from the schema embedded in the file (JSON with json.loads, protobuf with
mcap-protobuf-support's DecoderFactory), check the counts against the file's statistics and
the meta payloads, and print the message count per channel.

Usage: check_mcap.py FILE.mcap...   Exit status 0 when every file passes, 1 otherwise.
Needs: pip install mcap mcap-protobuf-support
"""
import json
import sys
from collections import Counter

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

POINT_FIELDS = [("x", 0, 8), ("y", 8, 8), ("z", 16, 8), ("vx", 24, 8), ("vy", 32, 8),
                ("vz", 40, 8), ("grain", 48, 5)]  # (name, offset, FLOAT64=8 / UINT32=5)
EXPECTED_TOPICS = {"/impact/meta", "/impact/events", "/impact/trajectories", "/viewer/grains"}


def check(path):
    """Returns a list of problems with the file (empty when it passes)."""
    problems = []
    counts = Counter()
    factory = DecoderFactory()
    decoders = {}
    metas, frames_seen = [], Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            return [f"{path}: no summary section"]
        topics = {ch.topic for ch in summary.channels.values()}
        # An empty shard registers no channels; any other has exactly the four.
        if topics != EXPECTED_TOPICS and not (not topics and summary.statistics.message_count == 0):
            problems.append(f"{path}: channels {sorted(topics)}, expected {sorted(EXPECTED_TOPICS)}")
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            topic = channel.topic
            try:
                if channel.message_encoding == "json":
                    if schema is None or schema.encoding != "jsonschema":
                        raise ValueError("JSON channel without a jsonschema schema")
                    json.loads(schema.data)
                    payload = json.loads(message.data)
                elif channel.message_encoding == "protobuf":
                    if channel.id not in decoders:
                        dec = factory.decoder_for(channel.message_encoding, schema)
                        if dec is None:
                            raise ValueError(f"no protobuf decoder for schema {schema.name if schema else None}")
                        decoders[channel.id] = dec
                    payload = decoders[channel.id](message.data)
                else:
                    raise ValueError(f"unexpected encoding {channel.message_encoding}")
                if topic == "/impact/meta":
                    metas.append(payload)
                    lo = payload["time_mapping"]["window_start_ns"]
                    if message.log_time != lo:
                        raise ValueError("meta not at its window start")
                elif topic == "/impact/trajectories":
                    fields = [(fl.name, fl.offset, fl.type) for fl in payload.fields]
                    if fields != POINT_FIELDS or payload.point_stride != 52:
                        raise ValueError(f"point layout {fields} stride {payload.point_stride}")
                    if len(payload.data) % 52:
                        raise ValueError("point data not a whole number of points")
                    frames_seen[message.log_time // 10_000_000_000] += 1
                elif topic == "/viewer/grains":
                    if not payload.entities or payload.entities[0].frame_id != "bed":
                        raise ValueError("scene update without entities in frame 'bed'")
            except Exception as e:  # noqa: BLE001 - every failure is a finding
                problems.append(f"{path}: {topic} message at log time {message.log_time}: {e}")
                if len(problems) > 20:
                    break
            counts[topic] += 1
        stats = summary.statistics
        if stats is not None and stats.message_count != sum(counts.values()):
            problems.append(f"{path}: statistics say {stats.message_count} messages, read {sum(counts.values())}")
        for m in metas:
            want = len(m["frame_times"])
            if frames_seen[m["slot"]] != want:
                problems.append(f"{path}: slot {m['slot']}: {frames_seen[m['slot']]} frames, meta says {want}")
        expected_events = sum(m["ejections"] + (1 if m["rebound"] else 0) for m in metas)
        if counts["/impact/events"] != expected_events:
            problems.append(f"{path}: {counts['/impact/events']} events, metas say {expected_events}")
        mapping = {m.name: m.metadata for m in reader.iter_metadata()}
        if "splash.time_mapping" not in mapping:
            problems.append(f"{path}: no splash.time_mapping metadata record")
        else:
            slots = json.loads(mapping["splash.time_mapping"]["slots"])
            if [s["slot"] for s in slots] != [m["slot"] for m in metas]:
                problems.append(f"{path}: time mapping slots differ from the meta messages")
        if "splash.job" in mapping:
            json.loads(mapping["splash.job"]["job"])
    print(f"{path}: {len(metas)} impacts")
    for topic in sorted(counts):
        print(f"  {topic}: {counts[topic]}")
    return problems


def main(paths):
    if not paths:
        print(__doc__, file=sys.stderr)
        return 2
    failed = False
    for p in paths:
        try:
            problems = check(p)
        except Exception as e:  # noqa: BLE001 - a reader failure fails the file
            problems = [f"{p}: {type(e).__name__}: {e}"]
        for line in problems:
            print("FAIL " + line, file=sys.stderr)
        failed |= bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
