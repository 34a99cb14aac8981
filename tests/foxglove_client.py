#!/usr/bin/env python3
"""An independent Foxglove WebSocket client for cdpr's live view (`cdpr bridge --foxglove`).

It speaks the Foxglove WebSocket protocol itself (subprotocol `foxglove.sdk.v1`, with the
`websockets` package) and decodes what it receives with Google's `protobuf` package from
the schemas the server advertises — no Foxglove code, so a schema or encoding the real
Foxglove app could not read fails here too.

It checks the channels advertised, subscribes to all of them, prints READY, then collects
until a line arrives on stdin (the test driving the robot says when it is done), and
prints one JSON summary line:

  channels    topic -> schema name
  capabilities what the server lets a viewer do (serverInfo)
  cables      the cable entity ids seen, each a 2-point line
  fixed       the ids of the fixed scene entities (frame, workspace, plate, sphere, ...)
  frames      the (parent, child) transforms seen
  tf_travel_m how far the world -> plate transform moved
  max_tf_truth_mm  largest distance between the shown plate position and the simulator's
              ground truth of the same sample
  sphere_turn_deg  how far the shown sphere (world -> plate -> sphere) turned
  max_sphere_truth_deg  largest angle between the shown sphere and the ground truth's
  anchor_max_m largest distance from the shown plate origin to a cable's plate end
  logs        the Log messages (level, name, text)
  telemetry   JSON telemetry samples decoded (each with 8 tensions)

Usage: python3 tests/foxglove_client.py ws://127.0.0.1:PORT ROBOT
"""

import base64
import json
import struct
import sys
import threading

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect


def decoder(schema_name, schema_b64):
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def qmul(a, b):
    """Hamilton product of quaternions given as (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def angle_deg(a, b):
    """The angle between two rotations given as unit quaternions (x, y, z, w)."""
    import math
    dot = abs(sum(x * y for x, y in zip(a, b)))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def main(url, robot):
    prefix = f"/cdpr/{robot}/"
    want = {
        "tf": ("foxglove.FrameTransform", "protobuf"),
        "scene": ("foxglove.SceneUpdate", "protobuf"),
        "log": ("foxglove.Log", "protobuf"),
        "telemetry": ("Telemetry", "json"),
        "truth": ("Truth", "json"),
    }
    with connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None, open_timeout=30) as ws:
        channels = {}
        capabilities = None
        while set(channels) != {prefix + k for k in want}:
            m = ws.recv(timeout=30)
            if isinstance(m, bytes):
                continue
            m = json.loads(m)
            if m["op"] == "serverInfo":
                capabilities = m.get("capabilities", [])
            if m["op"] == "advertise":
                for c in m["channels"]:
                    channels[c["topic"]] = c
        for k, (schema, enc) in want.items():
            c = channels[prefix + k]
            assert c["schemaName"] == schema, c
            assert c["encoding"] == enc, c
        subs = {}
        decoders = {}
        for i, (topic, c) in enumerate(sorted(channels.items()), start=1):
            subs[i] = topic
            if c["encoding"] == "protobuf":
                decoders[topic] = decoder(c["schemaName"], c["schema"])
        ws.send(json.dumps({"op": "subscribe",
                            "subscriptions": [{"id": i, "channelId": channels[t]["id"]} for i, t in subs.items()]}))
        print("READY", flush=True)
        done = threading.Event()
        threading.Thread(target=lambda: (sys.stdin.readline(), done.set()), daemon=True).start()

        cables, fixed, frames, logs = {}, set(), set(), []
        telemetry = 0
        plate_first = plate_last = None
        max_tf_truth = 0.0
        max_sphere_deg = 0.0
        q_plate = q_sphere = None
        sphere_turn_deg = 0.0
        q_sphere_first = None
        anchor_max = 0.0
        while not done.is_set():
            try:
                m = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            if not isinstance(m, bytes) or m[0] != 0x01:
                continue
            sub, _log_time = struct.unpack_from("<IQ", m, 1)
            topic, data = subs[sub], m[13:]
            what = topic[len(prefix):]
            if what == "tf":
                tf = decoders[topic].FromString(data)
                frames.add((tf.parent_frame_id, tf.child_frame_id))
                if (tf.parent_frame_id, tf.child_frame_id) == ("world", "plate"):
                    p = (tf.translation.x, tf.translation.y, tf.translation.z)
                    plate_first = plate_first or p
                    plate_last = p
                    r = tf.rotation
                    q_plate = (r.x, r.y, r.z, r.w)
                elif (tf.parent_frame_id, tf.child_frame_id) == ("plate", "sphere") and q_plate:
                    r = tf.rotation
                    q_sphere = qmul(q_plate, (r.x, r.y, r.z, r.w))
                    q_sphere_first = q_sphere_first or q_sphere
                    sphere_turn_deg = max(sphere_turn_deg, angle_deg(q_sphere_first, q_sphere))
            elif what == "scene":
                scene = decoders[topic].FromString(data)
                for e in scene.entities:
                    if e.id.startswith("cable-"):
                        assert len(e.lines) == 1 and len(e.lines[0].points) == 2, e
                        assert e.texts and e.texts[0].text.startswith("C" + e.id[6:]), e
                        cables[e.id] = e.texts[0].text
                        if plate_last is not None:
                            q = e.lines[0].points[1]
                            d = sum((a - b) ** 2 for a, b in zip((q.x, q.y, q.z), plate_last)) ** 0.5
                            anchor_max = max(anchor_max, d)
                    else:
                        fixed.add(e.id)
            elif what == "log":
                log = decoders[topic].FromString(data)
                logs.append([log.level, log.name, log.message])
            elif what == "telemetry":
                t = json.loads(data)
                assert len(t["tensions"]) == 8 and len(t["sphere_rate_desired"]) == 3, t
                telemetry += 1
            elif what == "truth":
                # The truth goes out right after the transform of the same sample.
                t = json.loads(data)
                if plate_last is not None:
                    d = sum((a - b) ** 2 for a, b in zip(plate_last, t["plate_position"])) ** 0.5
                    max_tf_truth = max(max_tf_truth, d)
                if q_sphere is not None:
                    w, x, y, z = t["sphere_orientation"]
                    max_sphere_deg = max(max_sphere_deg, angle_deg(q_sphere, (x, y, z, w)))
        travel = 0.0
        if plate_first is not None:
            travel = sum((a - b) ** 2 for a, b in zip(plate_first, plate_last)) ** 0.5
        print(json.dumps({
            "channels": {t: c["schemaName"] for t, c in channels.items()},
            "capabilities": capabilities,
            "cables": sorted(cables),
            "fixed": sorted(fixed),
            "frames": sorted(list(f) for f in frames),
            "tf_travel_m": travel,
            "max_tf_truth_mm": max_tf_truth * 1e3,
            "sphere_turn_deg": sphere_turn_deg,
            "max_sphere_truth_deg": max_sphere_deg,
            "anchor_max_m": anchor_max,
            "logs": logs,
            "telemetry": telemetry,
        }), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
