#!/usr/bin/env python3
"""Reads a cdpr recording with the `mcap` Python package (pip install mcap) and checks
that every message json-decodes and has the required properties of its channel's
JSON Schema (top level, and for Foxglove scene entities one level down).

Both of the package's readers are used the way a tool would call them:
`make_reader(f).iter_messages()` (seeking, from the summary when there is one) and
`NonSeekingReader(f).iter_messages()` (a linear read), and must agree. A killed recorder's
file has no summary but must read all the same, up to its last whole chunk.

Usage: python3 tests/mcap_read.py FILE.mcap
"""

import json
import sys
from collections import Counter

from mcap.reader import NonSeekingReader, make_reader


def main(path):
    counts = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json", channel
            assert schema is not None and schema.encoding == "jsonschema", channel.topic
            s = json.loads(schema.data)
            m = json.loads(message.data)
            assert isinstance(m, dict), channel.topic
            missing = [k for k in s.get("required", []) if k not in m]
            assert not missing, f"{channel.topic}: missing {missing} in {m}"
            if schema.name == "foxglove.SceneUpdate":
                req = s["properties"]["entities"]["items"]["required"]
                for e in m["entities"]:
                    assert all(k in e for k in req), e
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
