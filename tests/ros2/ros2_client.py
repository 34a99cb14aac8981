#!/usr/bin/env python3
"""A ROS 2 node as rmw_zenoh (Jazzy) would be, written without ROS and without cdpr's code:
the Python eclipse-zenoh client for the transport and the `rosbags` package's CDR
serializer (Stores.ROS2_JAZZY) for the messages, `xxhash` for GIDs.

Usage: ros2_client.py ENDPOINT ROBOT
Prints one JSON object on stdout with what it saw; tests/ros2_node.rs asserts on it.

What it does, in order, as a ROS 2 user's tools would:
1. finds the node `cdpr_<robot>` and its publishers, subscriptions and services from the
   liveliness tokens (`ros2 node list`, `ros2 topic list -t`, `ros2 service list`);
2. subscribes to joint_states, /tf, cables, diagnostics, sphere_rate_desired, and (late, with
   an AdvancedSubscriber asking for history, as rmw_zenoh's transient-local subscriptions do)
   /tf_static and robot_description; decodes them all with rosbags; checks each attachment;
3. declares itself on the graph (node, a cmd_vel publisher, a service client), calls
   acquire_control, publishes geometry_msgs/Twist on cmd_vel for 2 s, and watches the
   plate move in the bridge's ground truth (cdpr/<robot>/truth, JSON);
4. sends a malformed Twist and one from a second session that holds no control, and
   reads the bridge's events about them; calls release_control.
"""

import json
import os
import struct
import sys
import threading
import time
import traceback
import xml.etree.ElementTree as ET

import xxhash
import zenoh
import zenoh.ext
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

EP, ROBOT = sys.argv[1], sys.argv[2]
NS = f"/cdpr/{ROBOT}"
DOMAIN = 0

ts = get_typestore(Stores.ROS2_JAZZY)
# rosbags keeps messages under `pkg/msg/`: the service's halves are registered as messages
# (the CDR is the same; only rosbags' name differs from `std_srvs/srv/Trigger_Request`).
ts.register(get_types_from_msg("uint8 structure_needs_at_least_one_member", "std_srvs/msg/Trigger_Request"))
ts.register(get_types_from_msg("bool success\nstring message", "std_srvs/msg/Trigger_Response"))

TWIST = ("geometry_msgs::msg::dds_::Twist_",
         "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a")
TRIGGER = ("std_srvs::srv::dds_::Trigger_",
           "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f")


def conf():
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("connect/endpoints", json.dumps([EP]))
    c.insert_json5("scouting/multicast/enabled", "false")
    return c


def gid(token):
    """rmw_zenoh: XXH3-128 of the token, low 64 bits then high, each little-endian."""
    h = xxhash.xxh3_128_intdigest(token.encode())
    return (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


def attachment(seq, g):
    return struct.pack("<qq", seq, time.time_ns()) + b"\x10" + g


def parse_attachment(a):
    if a is None:
        return None
    b = a.to_bytes()
    if len(b) != 33 or b[16] != 0x10:
        return ("bad", len(b))
    seq, stamp = struct.unpack("<qq", b[:16])
    return (seq, stamp, b[17:].hex())


def tokens():
    out = []
    for r in session.liveliness().get(f"@ros2_lv/{DOMAIN}/**", timeout=3.0):
        if r.ok is not None:
            out.append(str(r.ok.key_expr))
    return out


def main():
    global session
    session = zenoh.open(conf())
    zid = str(session.zid())
    result = {}

    # 1. The graph.
    deadline = time.time() + 10
    node = []
    while time.time() < deadline:
        toks = tokens()
        node = [t for t in toks if t.split("/")[5] == "NN" and t.split("/")[8] == f"cdpr_{ROBOT}"]
        if node:
            break
        time.sleep(0.2)
    assert node, f"no node cdpr_{ROBOT} among {toks}"
    bridge_zid = node[0].split("/")[2]
    mine = [t.split("/") for t in toks if t.split("/")[2] == bridge_zid]
    result["node"] = {"namespace": mine[0][7].replace("%", "/"), "name": mine[0][8]}
    endpoints = {}
    for p in mine:
        if p[5] == "NN":
            continue
        name = p[9].replace("%", "/")
        endpoints[name] = {"kind": p[5], "type": p[10], "hash": p[11], "qos": p[12],
                           "gid": gid("/".join(p)).hex()}
    result["endpoints"] = endpoints


    def key_of(name):
        e = endpoints[name]
        return f"{DOMAIN}/{name.strip('/')}/{e['type']}/{e['hash']}"


    # 2. Subscriptions.
    lock = threading.Lock()
    seen = {}


    def on(name, typename):
        def cb(sample):
            att = parse_attachment(sample.attachment)
            with lock:
                s = seen.setdefault(name, {"n": 0, "att": [], "last": None, "errors": []})
                s["n"] += 1
                s["att"].append(att)
                try:
                    s["last"] = ts.deserialize_cdr(bytes(sample.payload.to_bytes()), typename)
                except Exception as e:  # noqa: BLE001 -- reported, the test fails on it
                    s["errors"].append(repr(e))
        return cb


    subs = []
    for name, typename in [
        (f"{NS}/joint_states", "sensor_msgs/msg/JointState"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        (f"{NS}/cables", "visualization_msgs/msg/MarkerArray"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        (f"{NS}/sphere_rate_desired", "geometry_msgs/msg/Vector3Stamped"),
        (f"{NS}/tensions", "std_msgs/msg/Float64MultiArray"),
    ]:
        subs.append(session.declare_subscriber(key_of(name), on(name, typename)))
    # Transient local, joining late: history from the publisher's cache.
    hist = zenoh.ext.HistoryConfig(detect_late_publishers=True, max_samples=1)
    for name, typename in [("/tf_static", "tf2_msgs/msg/TFMessage"),
                           (f"{NS}/robot_description", "std_msgs/msg/String")]:
        subs.append(zenoh.ext.declare_advanced_subscriber(session, key_of(name), on(name, typename), history=hist))

    truth = []
    subs.append(session.declare_subscriber(f"cdpr/{ROBOT}/truth",
                                           lambda s: truth.append(json.loads(s.payload.to_bytes()))))
    events = []
    subs.append(session.declare_subscriber(f"cdpr/{ROBOT}/events",
                                           lambda s: events.append(json.loads(s.payload.to_bytes()))))
    time.sleep(2.5)  # > 1 s: one diagnostics array at least

    # 3. Be a ROS 2 node: a node token, a cmd_vel publisher token, a service client token.
    me = f"@ros2_lv/{DOMAIN}/{zid}/0/0/NN/%/%/py_teleop"
    pub_tok = (f"@ros2_lv/{DOMAIN}/{zid}/0/1/MP/%/%/py_teleop/{(NS + '/cmd_vel').replace('/', '%')}/"
               f"{TWIST[0]}/{TWIST[1]}/::,10:,:,:,,")
    cli_tok = (f"@ros2_lv/{DOMAIN}/{zid}/0/2/SC/%/%/py_teleop/{(NS + '/acquire_control').replace('/', '%')}/"
               f"{TRIGGER[0]}/{TRIGGER[1]}/::,10:,:,:,,")
    toks_held = [session.liveliness().declare_token(t) for t in (me, pub_tok, cli_tok)]
    time.sleep(0.5)
    client_seq = [0]


    def call(service):
        client_seq[0] += 1
        req = ts.serialize_cdr(ts.types["std_srvs/msg/Trigger_Request"](structure_needs_at_least_one_member=0),
                               "std_srvs/msg/Trigger_Request")
        key = f"{DOMAIN}/{NS.strip('/')}/{service}/{TRIGGER[0]}/{TRIGGER[1]}"
        replies = session.get(key, payload=bytes(req), attachment=attachment(client_seq[0], gid(cli_tok)),
                              target=zenoh.QueryTarget.ALL_COMPLETE, timeout=5.0)
        for r in replies:
            if r.ok is not None:
                att = parse_attachment(r.ok.attachment)
                res = ts.deserialize_cdr(bytes(r.ok.payload.to_bytes()), "std_srvs/msg/Trigger_Response")
                return {"success": bool(res.success), "message": res.message,
                        "seq_echoed": att is not None and att[0] == client_seq[0],
                        "gid_echoed": att is not None and att[2] == gid(cli_tok).hex()}
        return None


    result["acquire"] = call("acquire_control")
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    Twist = ts.types["geometry_msgs/msg/Twist"]
    twist = bytes(ts.serialize_cdr(Twist(linear=Vector3(x=0.1, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=1.0)),
                                   "geometry_msgs/msg/Twist"))
    start = truth[-1]["plate_position"] if truth else None
    cmd_key = key_of(f"{NS}/cmd_vel")
    for i in range(40):  # 2 s at 20 Hz, as teleop_twist_joy would
        session.put(cmd_key, twist, attachment=attachment(i + 1, gid(pub_tok)))
        time.sleep(0.05)
    time.sleep(0.5)
    end = truth[-1]["plate_position"] if truth else None
    result["plate_start"], result["plate_end"] = start, end

    # 4. A malformed Twist (cut short), and a second session without control.
    session.put(cmd_key, twist[:30], attachment=attachment(41, gid(pub_tok)))
    other = zenoh.open(conf())
    ozid = str(other.zid())
    o_pub = (f"@ros2_lv/{DOMAIN}/{ozid}/0/1/MP/%/%/intruder/{(NS + '/cmd_vel').replace('/', '%')}/"
             f"{TWIST[0]}/{TWIST[1]}/::,10:,:,:,,")
    o_tokens = [other.liveliness().declare_token(f"@ros2_lv/{DOMAIN}/{ozid}/0/0/NN/%/%/intruder"),
                other.liveliness().declare_token(o_pub)]
    time.sleep(0.5)
    other.put(cmd_key, twist, attachment=attachment(1, gid(o_pub)))
    time.sleep(0.5)
    result["release"] = call("release_control")
    time.sleep(0.5)

    with lock:
        summary = {}
        for name, s in seen.items():
            atts = [a for a in s["att"]]
            good = [a for a in atts if isinstance(a, tuple) and len(a) == 3 and a[0] != "bad"]
            seqs = [a[0] for a in good]
            summary[name] = {
                "n": s["n"], "errors": s["errors"][:3],
                "attachments_ok": len(good) == len(atts),
                "seq_increasing": all(b > a for a, b in zip(seqs, seqs[1:])),
                "seqs_distinct": len(set(seqs)),
                "gid_matches_token": bool(good) and all(a[2] == endpoints[name]["gid"] for a in good),
            }
        result["topics"] = summary
        js = seen.get(f"{NS}/joint_states", {}).get("last")
        if js is not None:
            result["joint_states"] = {"name": list(js.name), "position": list(js.position),
                                      "velocity": list(js.velocity), "effort": list(js.effort)}
        tf = seen.get("/tf", {}).get("last")
        if tf is not None:
            result["tf"] = [[t.header.frame_id, t.child_frame_id,
                             [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]]
                            for t in tf.transforms]
            if truth:
                p = [t for t in tf.transforms if t.child_frame_id == "plate"][0].transform.translation
                q = truth[-1]["plate_position"]
                result["tf_vs_truth_mm"] = 1000 * ((p.x - q[0]) ** 2 + (p.y - q[1]) ** 2 + (p.z - q[2]) ** 2) ** 0.5
        st = seen.get("/tf_static", {}).get("last")
        if st is not None:
            result["tf_static"] = [[t.header.frame_id, t.child_frame_id] for t in st.transforms]
        rd = seen.get(f"{NS}/robot_description", {}).get("last")
        if rd is not None:
            root = ET.fromstring(rd.data)
            result["urdf"] = {"links": [l.get("name") for l in root.findall("link")],
                              "joints": [[j.get("name"), j.get("type"), j.find("parent").get("link"),
                                          j.find("child").get("link")] for j in root.findall("joint")]}
        cab = seen.get(f"{NS}/cables", {}).get("last")
        if cab is not None:
            result["cables"] = [{"id": m.id, "type": m.type, "points": len(m.points),
                                 "color": [m.colors[0].r, m.colors[0].g, m.colors[0].b] if len(m.colors) else None}
                                for m in cab.markers]
        dg = seen.get("/diagnostics", {}).get("last")
        if dg is not None:
            result["diagnostics"] = [[int(s.level), s.name, s.message] for s in dg.status]
    result["events"] = [[e.get("kind"), e.get("reason"), e.get("source_id"), e.get("message")]
                        for e in events]
    # configs/ros2/cdpr.rviz is valid YAML naming topics this node publishes.
    from ruamel.yaml import YAML
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "..", "..", "configs", "ros2", "cdpr.rviz")) as f:
        rviz = YAML(typ="safe").load(f)
    result["rviz_topics"] = [d["Topic"]["Value"] if "Topic" in d else d.get("Description Topic", {}).get("Value")
                             for d in rviz["Visualization Manager"]["Displays"]
                             if "Topic" in d or "Description Topic" in d]
    result["my_operator"] = "ros2_" + "".join(c for c in zid if c in "0123456789abcdef")[:11]
    print(json.dumps(result), flush=True)
    for t in toks_held + o_tokens:
        t.undeclare()
    other.close()
    session.close()


if __name__ == "__main__":
    try:
        main()
    except Exception:  # noqa: BLE001 -- any failure: say it and exit now (Zenoh's threads
        traceback.print_exc()  # would keep a failed script alive)
        sys.stdout.flush()
        os._exit(1)
    os._exit(0)
