#!/usr/bin/env python3
"""Reads a cdpr recording with the `mcap` Python package (pip install mcap) and checks
that every message decodes: cdpr's own channels as JSON with the required properties of
their JSON Schema; the Foxglove channels (`tf`, `scene`, `log`) as protobuf, decoded with
Google's `protobuf` package (pip install protobuf) from the schema in the file, as the
Foxglove app would: transforms name their frames, scene entities have ids, a cable entity
is a 2-point line, log lines have text.

Both of the package's readers are used the way a tool would call them:
`make_reader(f).iter_messages()` (seeking, from the summary when there is one) and
`NonSeekingReader(f).iter_messages()` (a linear read), and must agree. A killed recorder's
file has no summary but must read all the same, up to its last whole chunk.

Usage: python3 tests/mcap_read.py FILE.mcap
"""

import json
import sys
from collections import Counter

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import NonSeekingReader, make_reader


def protobuf_class(schema):
    """The message class of a protobuf schema record (a FileDescriptorSet)."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def check_foxglove(schema_name, m):
    if schema_name == "foxglove.FrameTransform":
        assert m.parent_frame_id and m.child_frame_id, m
    elif schema_name == "foxglove.SceneUpdate":
        for e in m.entities:
            assert e.id and e.frame_id, e
            if e.id.startswith("cable-"):
                assert len(e.lines) == 1 and len(e.lines[0].points) == 2, e
    elif schema_name == "foxglove.Log":
        assert m.message and m.name, m
    else:
        raise AssertionError(f"unexpected protobuf schema {schema_name}")


def main(path):
    counts = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        classes = {}
        for schema, channel, message in reader.iter_messages():
            assert schema is not None, channel.topic
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf", channel.topic
                if schema.id not in classes:
                    classes[schema.id] = protobuf_class(schema)
                check_foxglove(schema.name, classes[schema.id].FromString(message.data))
                counts[channel.topic] += 1
                continue
            assert channel.message_encoding == "json", channel
            assert schema.encoding == "jsonschema", channel.topic
            s = json.loads(schema.data)
            m = json.loads(message.data)
            assert isinstance(m, dict), channel.topic
            missing = [k for k in s.get("required", []) if k not in m]
            assert not missing, f"{channel.topic}: missing {missing} in {m}"
            counts[channel.topic] += 1
        if summary is not None and summary.statistics is not None:
            assert sum(counts.values()) == summary.statistics.message_count
        names = [a.name for a in reader.iter_attachments()]
        assert "robot.toml" in names, names
    with open(path, "rb") as f:
        linear = Counter(c.topic for _, c, _ in NonSeekingReader(f).iter_messages())
    assert linear == counts, (linear, counts)
    print(f"summary: {'yes' if summary is not None else 'no (killed recorder?)'}")
    for topic, n in sorted(counts.items()):
        print(f"{topic}: {n} messages ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
